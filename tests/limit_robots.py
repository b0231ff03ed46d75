"""Unseen robots with realistic limits, written as URDF text into a folder
(no shipped robot or scenario uses them): tests/test_robots_at_limits.py
runs them at their joint, velocity and effort limits.

- :func:`write_scara`: a SCARA, revolute ``shoulder``, revolute ``elbow``
  (both about the vertical z axis), a vertical prismatic ``quill`` (axis z,
  gravity −z: its actuator holds the weight below it) and a revolute
  ``wrist``; effort limits 120 N m, 60 N m, 250 N, 10 N m. The true copy is
  heavier (links × :data:`SCARA_TRUE_SCALE`, and a 0.5 kg tool on the
  wrist), with viscous damping.
- :func:`write_ur5_like`: a six-joint arm with the UR5's layout, masses and
  link lengths (shoulder_pan, shoulder_lift, elbow, wrist_1, wrist_2,
  wrist_3), the UR5's effort limits (150 N m on the three big joints, 28 N m
  on the wrists), 3.15 / 3.2 rad/s velocity limits, ``shoulder_lift``
  limited to [−π, 0.0] and ``elbow`` to [−2.8, 2.8], harmonic-drive
  reflected rotor inertia on every joint; the true copy 1.25 times heavier.
- :func:`write_pendulum`: one revolute joint, a 1 kg point mass at 0.4 m.

Every joint has a ``<transmission>``; every link a valid inertia.
"""

from pathlib import Path

SCARA_JOINTS = ("shoulder", "elbow", "quill", "wrist")
SCARA_EFFORT = (120.0, 60.0, 250.0, 10.0)     # N m, N m, N, N m
SCARA_VELOCITY = (3.0, 4.0, 1.0, 8.0)         # rad/s, rad/s, m/s, rad/s
SCARA_TRUE_SCALE = 1.3
SCARA_TOOL_MASS = 0.5                         # kg, true copy only

UR5_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1",
              "wrist_2", "wrist_3")
UR5_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
UR5_VELOCITY = (3.15, 3.15, 3.15, 3.2, 3.2, 3.2)
UR5_LOWER = (-6.2832, -3.1416, -2.8, -6.2832, -6.2832, -6.2832)
UR5_UPPER = (6.2832, 0.0, 2.8, 6.2832, 6.2832, 6.2832)
UR5_TRUE_SCALE = 1.25

PENDULUM_MASS, PENDULUM_LENGTH, PENDULUM_EFFORT = 1.0, 0.4, 20.0

_HEADER = ('<?xml version="1.0"?>\n'
           '<robot name="{name}" xmlns:drake="http://drake.mit.edu">\n'
           '  <link name="base"/>\n'
           '  <joint name="weld" type="fixed"><parent link="world"/>'
           '<child link="base"/></joint>\n')


def _inertial(mass, com, diag) -> str:
    ixx, iyy, izz = diag
    return (f'    <inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/>'
            f'<mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" '
            f'izz="{izz}"/></inertial>\n')


def _link(name, mass, com, diag) -> str:
    return (f'  <link name="{name}">\n{_inertial(mass, com, diag)}'
            f'  </link>\n')


def _joint(name, kind, parent, child, origin, axis, lower, upper, effort,
           velocity, damping=0.0, rotor_inertia=0.0, gear_ratio=1.0,
           rpy=(0.0, 0.0, 0.0)) -> str:
    rotor = ""
    if rotor_inertia:
        rotor = (f'      <drake:rotor_inertia value="{rotor_inertia}"/>\n'
                 f'      <drake:gear_ratio value="{gear_ratio}"/>\n')
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="{origin[0]} {origin[1]} {origin[2]}" '
        f'rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>\n'
        f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
        f'    <limit lower="{lower}" upper="{upper}" effort="{effort}" '
        f'velocity="{velocity}"/>\n'
        f'    <dynamics damping="{damping}"/>\n'
        f'  </joint>\n'
        f'  <transmission type="SimpleTransmission" name="{name}_trans">\n'
        f'    <actuator name="{name}_motor">\n{rotor}    </actuator>\n'
        f'    <joint name="{name}"/>\n'
        f'    <mechanicalReduction>1</mechanicalReduction>\n'
        f'  </transmission>\n')


def _rod(mass, length, axis="x"):
    """A uniform rod's centre of mass and central inertia along ``axis``."""
    along = mass * length ** 2 / 12.0
    thin = max(1e-4 * mass, 1e-6)
    if axis == "x":
        return (length / 2, 0.0, 0.0), (thin, along + thin, along + thin)
    return (0.0, 0.0, length / 2), (along + thin, along + thin, thin)


def scara_urdf(name: str, scale: float = 1.0, tool_mass: float = 0.0,
               damping: float = 0.0) -> str:
    """A SCARA: two horizontal links (0.4 m, 0.3 m) turning about z, a
    vertical quill sliding along z in [−0.2, 0.0] m and a wrist at its
    foot. ``scale`` multiplies every link's mass and inertia; ``tool_mass``
    adds a point-like tool below the wrist."""
    lower = (-2.5, -2.5, -0.2, -6.0)
    upper = (2.5, 2.5, 0.0, 6.0)
    com1, diag1 = _rod(8.0 * scale, 0.4)
    com2, diag2 = _rod(5.0 * scale, 0.3)
    m3 = 2.0 * scale
    m4 = 0.6 * scale + tool_mass
    body = [_HEADER.format(name=name),
            _link("link1", 8.0 * scale, com1, diag1),
            _link("link2", 5.0 * scale, com2, diag2),
            _link("quill_rod", m3, (0.0, 0.0, -0.15),
                  (0.015 * scale, 0.015 * scale, 0.002 * scale)),
            _link("tool", m4, (0.0, 0.0, -0.05),
                  (0.004 * scale + 0.002 * tool_mass,
                   0.004 * scale + 0.002 * tool_mass,
                   0.003 * scale + 0.002 * tool_mass))]
    chain = (("shoulder", "revolute", "base", "link1", (0, 0, 0.5)),
             ("elbow", "revolute", "link1", "link2", (0.4, 0, 0)),
             ("quill", "prismatic", "link2", "quill_rod", (0.3, 0, 0)),
             ("wrist", "revolute", "quill_rod", "tool", (0, 0, -0.3)))
    for j, (joint, kind, parent, child, origin) in enumerate(chain):
        body.append(_joint(joint, kind, parent, child, origin, (0, 0, 1),
                           lower[j], upper[j], SCARA_EFFORT[j],
                           SCARA_VELOCITY[j], damping=damping))
    body.append("</robot>\n")
    return "".join(body)


def ur5_like_urdf(name: str, scale: float = 1.0,
                  damping: float = 0.0) -> str:
    """The UR5's kinematic layout (joint axes z, y, y, y, z, y in their
    parents' frames; upper arm 0.425 m, forearm 0.392 m), its link masses
    times ``scale``, its limits, and reflected rotor inertia (gear ratio
    101) on every joint, 0.4 kg m² on the big three, 0.1 on the wrists."""
    masses = (3.7, 8.393, 2.275, 1.219, 1.219, 0.1879)
    links = (("shoulder_link", masses[0], (0, 0, 0), (0.010, 0.010, 0.006)),
             ("upper_arm_link", masses[1], (0, 0, 0.2125),
              (0.134, 0.134, 0.015)),
             ("forearm_link", masses[2], (0, 0, 0.196),
              (0.031, 0.031, 0.004)),
             ("wrist_1_link", masses[3], (0, 0.093, 0),
              (0.0022, 0.0022, 0.0021)),
             ("wrist_2_link", masses[4], (0, 0, 0.095),
              (0.0022, 0.0022, 0.0021)),
             ("wrist_3_link", masses[5], (0, 0.065, 0),
              (0.0001, 0.0001, 0.0001)))
    chain = (("base", "shoulder_link", (0, 0, 0.089159), (0, 0, 1)),
             ("shoulder_link", "upper_arm_link", (0, 0.13585, 0), (0, 1, 0)),
             ("upper_arm_link", "forearm_link", (0, -0.1197, 0.425),
              (0, 1, 0)),
             ("forearm_link", "wrist_1_link", (0, 0, 0.39225), (0, 1, 0)),
             ("wrist_1_link", "wrist_2_link", (0, 0.093, 0), (0, 0, 1)),
             ("wrist_2_link", "wrist_3_link", (0, 0, 0.09465), (0, 1, 0)))
    body = [_HEADER.format(name=name)]
    for link, mass, com, diag in links:
        body.append(_link(link, scale * mass, com,
                          tuple(scale * d for d in diag)))
    for j, (parent, child, origin, axis) in enumerate(chain):
        rotor = (0.4 if j < 3 else 0.1) / 101.0 ** 2
        body.append(_joint(UR5_JOINTS[j], "revolute", parent, child, origin,
                           axis, UR5_LOWER[j], UR5_UPPER[j], UR5_EFFORT[j],
                           UR5_VELOCITY[j], damping=damping,
                           rotor_inertia=rotor, gear_ratio=101.0))
    body.append("</robot>\n")
    return "".join(body)


def pendulum_urdf(name: str = "limit_pendulum") -> str:
    """One revolute joint about y, gravity −z, q = 0 hanging down: a point
    mass (a small sphere's inertia) at the end of a massless rod."""
    m, length = PENDULUM_MASS, PENDULUM_LENGTH
    return "".join([
        _HEADER.format(name=name),
        _link("bob", m, (0, 0, -length), (4e-4, 4e-4, 4e-4)),
        _joint("swing", "revolute", "base", "bob", (0, 0, 0), (0, 1, 0),
               -10.0, 10.0, PENDULUM_EFFORT, 20.0, damping=0.05),
        "</robot>\n"])


def _write(folder, texts: dict) -> tuple:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for file_name, text in texts.items():
        path = folder / file_name
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return tuple(paths)


def write_scara(folder):
    """scara_nominal.urdf and scara_true.urdf in ``folder``; their paths."""
    return _write(folder, {
        "scara_nominal.urdf": scara_urdf("scara_nominal"),
        "scara_true.urdf": scara_urdf("scara_true", SCARA_TRUE_SCALE,
                                      SCARA_TOOL_MASS, damping=0.2)})


def write_ur5_like(folder):
    """ur5_nominal.urdf and ur5_true.urdf in ``folder``; their paths."""
    return _write(folder, {
        "ur5_nominal.urdf": ur5_like_urdf("ur5_nominal"),
        "ur5_true.urdf": ur5_like_urdf("ur5_true", UR5_TRUE_SCALE,
                                       damping=0.5)})


def write_pendulum(folder):
    """pendulum.urdf in ``folder`` (nominal and true alike); its path."""
    return _write(folder, {"pendulum.urdf": pendulum_urdf()})[0]
