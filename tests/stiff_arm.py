"""An unseen four-joint arm written as a new user would: uniform rods, no
reflected rotor inertia, a light wrist (the last link's inertia about its
joint is 0.004 kg m²), so the continuous closed loop is stiff. The true
arm carries a 1 kg tool at the wrist's end that the model does not know,
and its links are heavier. No shipped robot or scenario uses it; the
integrator-choice tests and scripts/benchmark.py's "stiff loops" table run
on it. :func:`write_feather_arm` writes the same arm with a featherweight
wrist and a true arm close to its model, where every baseline's own gains
make the loop stiff.

Planar, vertical (x-z plane, joint axes (0, -1, 0), gravity -z).
"""

from pathlib import Path

from light_arm import _joint  # the same joint, without rotor inertia

MASSES = (3.0, 2.0, 1.0, 0.3)
LENGTHS = (0.5, 0.4, 0.3, 0.2)
TRUE_SCALES = (1.2, 1.3, 1.5, 1.6)
TOOL_MASS = 1.0          # kg, at the wrist's end, in the true arm only
DAMPING = 0.1            # N m s/rad, true arm only


def _link(i: int, mass: float, length: float, tool: float = 0.0) -> str:
    # A uniform rod (centre at length / 2) plus a point mass ``tool`` at its
    # end, as one body: the combined centre of mass and inertia about it.
    total = mass + tool
    com = (mass * length / 2 + tool * length) / total
    izz = (mass * length ** 2 / 12 + mass * (length / 2 - com) ** 2
           + tool * (length - com) ** 2)
    return f"""
  <link name="link{i}">
    <inertial>
      <origin xyz="{com} 0 0"/>
      <mass value="{total}"/>
      <inertia ixx="{1e-4 * total}" ixy="0" ixz="0" iyy="{izz}" iyz="0"
               izz="{izz}"/>
    </inertial>
  </link>"""


def stiff_arm_urdf(name: str, scales=(1.0,) * 4, damping: float = 0.0,
                   tool: float = 0.0, masses=MASSES,
                   lengths=LENGTHS) -> str:
    """The arm's URDF text; ``scales`` multiply each link's mass and
    inertia, ``tool`` (kg) is a point mass at the last link's end."""
    body = ['<?xml version="1.0"?>',
            f'<robot name="{name}" xmlns:drake="http://drake.mit.edu">',
            '  <link name="base"/>',
            '  <joint name="weld" type="fixed"><parent link="world"/>'
            '<child link="base"/></joint>']
    parent, offset = "base", 0.0
    for i, (mass, length, k) in enumerate(zip(masses, lengths, scales),
                                          start=1):
        body.append(_link(i, k * mass, length,
                          tool if i == len(masses) else 0.0))
        body.append(_joint(i, parent, offset, damping, rotor_inertia=0.0))
        parent, offset = f"link{i}", length
    body.append("</robot>")
    return "\n".join(body)


FEATHER_MASSES = (3.0, 2.0, 1.0, 0.1)
FEATHER_LENGTHS = (0.5, 0.4, 0.3, 0.15)
"""A featherweight wrist: 0.1 kg, 0.15 m, 7.5e-4 kg m² about its joint."""
FEATHER_TRUE_SCALES = (1.1, 1.1, 1.1, 1.1)


def _write(folder, models):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    urls = []
    for name, text in models:
        path = folder / f"{name}.urdf"
        path.write_text(text)
        urls.append(path.resolve().as_uri())
    return tuple(urls)


def write_stiff_arm(folder):
    """Writes stiff4_nominal.urdf and stiff4_true.urdf into ``folder``;
    returns their file:// URLs (nominal, true)."""
    return _write(folder, (
        ("stiff4_nominal", stiff_arm_urdf("stiff4_nominal")),
        ("stiff4_true", stiff_arm_urdf("stiff4_true", TRUE_SCALES, DAMPING,
                                       TOOL_MASS))))


def write_feather_arm(folder):
    """The same four-link arm with a featherweight wrist
    (:data:`FEATHER_MASSES`) and a true arm only 10 % heavier, without the
    tool: a gain over the wrist's inertia (a baseline's matched gains,
    k_a / m ≈ 27,000 1/s) stays as fast on the true arm. Writes
    feather4_nominal.urdf and feather4_true.urdf; returns their file://
    URLs (nominal, true)."""
    shape = dict(masses=FEATHER_MASSES, lengths=FEATHER_LENGTHS)
    return _write(folder, (
        ("feather4_nominal", stiff_arm_urdf("feather4_nominal", **shape)),
        ("feather4_true", stiff_arm_urdf("feather4_true",
                                         FEATHER_TRUE_SCALES, DAMPING,
                                         **shape))))


def stiff_arm_trajectory():
    """Sinusoids on every joint (a SinusoidalTrajectory)."""
    from rsdac_drake.sim.trajectories import SinusoidalTrajectory
    return SinusoidalTrajectory(q0=[0.2, 0.4, -0.3, 0.2],
                                amplitude=[0.4, 0.4, 0.5, 0.6],
                                frequency=[0.25, 0.3, 0.4, 0.5])
