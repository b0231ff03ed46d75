"""A four-joint arm written as a new user would write it, and its usual
mistakes: reusable by any test that needs a robot unlike the shipped ones.

The arm: a base welded to the world, a shoulder yaw ``j1`` (z), a shoulder
pitch ``j2``, an elbow pitch ``j3`` and a wrist pitch ``j4`` (y axes), links
``base``, ``l1`` … ``l4``; no reflected rotor inertia, and a light wrist
(0.004 kg m² about its joint axis, :data:`WRIST_INERTIA`). The true copy
(``true=True``) is 20 % heavier link by link and carries a 1 kg ``tool``
welded to the wrist. With ``prismatic=True``, ``j3`` slides along the upper
arm (a telescoping forearm, limits in m and N).

Options make the variants a user meets: ``continuous`` (``j1`` continuous),
``mid_fixed`` (a bracket link welded between the upper arm and ``j3``),
``actuator_order`` (the ``<transmission>`` elements in another order than
the joints), and the mistakes: ``transmissions=False``, ``weld=False`` (a
floating base), ``no_inertial`` / ``zero_mass`` (link names),
``joint_names`` (renamed joints) and ``joints=3`` (one fewer joint).
``mesh`` gives every link a ``<mesh filename=…/>`` visual.
"""

from pathlib import Path

# (link, mass kg, com along the link m, central inertia about the joint axis
# kg m², length to the next joint m)
LINKS = (("l1", 2.0, 0.05, 0.010, 0.10),
         ("l2", 1.5, 0.20, 0.020, 0.40),
         ("l3", 1.0, 0.15, 0.008, 0.30),
         ("l4", 0.4, 0.08, 0.00144, 0.15))
WRIST_INERTIA = 0.00144 + 0.4 * 0.08 ** 2   # 0.004 kg m² about j4
TRUE_SCALE = 1.2
TOOL_MASS = 1.0
EFFORT = (60.0, 60.0, 30.0, 10.0)
NAMES = ("j1", "j2", "j3", "j4")


def transmission(joint: str) -> str:
    """The ``<transmission>`` a user adds for ``joint``."""
    return (f'<transmission name="{joint}_trans" type="SimpleTransmission">'
            f'<actuator name="{joint}_motor"/><joint name="{joint}"/>'
            '<mechanicalReduction>1</mechanicalReduction></transmission>')


def arm4_urdf(name: str = "arm4", *, true: bool = False,
              prismatic: bool = False, continuous: bool = False,
              mid_fixed: bool = False, actuator_order=None,
              transmissions: bool = True, weld: bool = True,
              no_inertial=(), zero_mass=(), joint_names=NAMES,
              joints: int = 4, mesh: str = "") -> str:
    """The URDF text of the arm (see the module's docstring)."""
    scale = TRUE_SCALE if true else 1.0
    parts = ['<?xml version="1.0"?>', f'<robot name="{name}">',
             '  <link name="base"><inertial><mass value="3"/><inertia '
             'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
             '</inertial></link>']
    if weld:
        parts.append('  <joint name="base_weld" type="fixed"><parent '
                     'link="world"/><child link="base"/></joint>')
    parent, origin = "base", "0 0 0.1"
    for i, (link, mass, com, inertia, length) in enumerate(LINKS[:joints]):
        joint = joint_names[i]
        visual = ("" if not mesh else
                  f'<visual><geometry><mesh filename="{mesh}"/></geometry>'
                  '</visual>')
        if link in no_inertial:
            parts.append(f'  <link name="{link}">{visual}</link>')
        else:
            m = 0.0 if link in zero_mass else mass * scale
            j = 0.0 if link in zero_mass else inertia * scale
            parts.append(
                f'  <link name="{link}">{visual}<inertial><origin '
                f'xyz="{com} 0 0"/><mass value="{m}"/><inertia '
                f'ixx="{j / 4}" ixy="0" ixz="0" iyy="{j}" iyz="0" '
                f'izz="{j}"/></inertial></link>')
        if i == 0:
            kind, axis = ("continuous" if continuous else "revolute"), "0 0 1"
        elif i == 2 and prismatic:
            kind, axis = "prismatic", "1 0 0"
        else:
            kind, axis = "revolute", "0 1 0"
        limits = ('lower="-0.1" upper="0.2"' if kind == "prismatic"
                  else 'lower="-3" upper="3"')
        if kind == "continuous":
            limits = ""
        if i == 2 and mid_fixed:  # a bracket between l2 and j3
            parts += ['  <link name="bracket"/>',
                      f'  <joint name="bracket_weld" type="fixed"><parent '
                      f'link="{parent}"/><child link="bracket"/><origin '
                      f'xyz="{origin}"/></joint>']
            parent, origin = "bracket", "0 0 0"
        parts.append(
            f'  <joint name="{joint}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{origin}"/><axis '
            f'xyz="{axis}"/><limit effort="{EFFORT[i]}" {limits} '
            'velocity="5"/></joint>')
        parent, origin = link, f"{length} 0 0"
    if true:
        parts += [f'  <link name="tool"><inertial><origin xyz="0.05 0 0"/>'
                  f'<mass value="{TOOL_MASS}"/><inertia ixx="0.001" ixy="0" '
                  'ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>'
                  '</link>',
                  f'  <joint name="tool_weld" type="fixed"><parent '
                  f'link="{parent}"/><child link="tool"/><origin '
                  f'xyz="{origin}"/></joint>']
    if transmissions:
        order = list(actuator_order or range(joints))
        parts += ["  " + transmission(joint_names[k]) for k in order]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_arm4(folder, nominal=None, true=None, **options):
    """Writes ``arm4_nominal.urdf`` and ``arm4_true.urdf`` into ``folder``;
    ``options`` go to both files, ``nominal`` / ``true`` (dicts) to one.
    Returns the two paths (nominal, true)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for label, extra, is_true in (("nominal", nominal, False),
                                  ("true", true, True)):
        path = folder / f"arm4_{label}.urdf"
        path.write_text(arm4_urdf(f"arm4_{label}", true=is_true,
                                  **{**options, **(extra or {})}),
                        encoding="utf-8")
        paths.append(path)
    return tuple(paths)


def write_arm4_scenario(folder, nominal="arm4_nominal.urdf",
                        true="arm4_true.urdf", controllers=("rdac", "idc"),
                        duration: float = 0.2, extra: str = "") -> Path:
    """A short scenario for the arm in ``folder`` (``arm4.yaml``): small
    sinusoids about a bent pose; returns its path."""
    kinds = ", ".join(f"{{kind: {kind}}}" for kind in controllers)
    path = Path(folder) / "arm4.yaml"
    path.write_text(f"""\
robot: {{nominal_model: {nominal}, true_model: {true}}}
trajectory: !Sinusoids {{q0: [0.0, 0.3, 0.05, -0.3], amplitude: 0.05, frequency: 0.5}}
controllers: [{kinds}]
duration: {duration}
settle_time: {duration / 2}
{extra}""", encoding="utf-8")
    return path
