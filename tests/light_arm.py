"""An unseen three-link arm with a light distal link, written to a folder
(no shipped robot or scenario uses it): the sampled-loop tests and
scripts/sampled_soak.py run on it.

Planar, vertical (x-z plane, joint axes (0, -1, 0), gravity -z), uniform
rods. Nominal masses 3.0, 2.0, 0.4 kg, lengths 0.6, 0.5, 0.6 m, a reflected
rotor inertia of 0.036 kg m² on each joint (the same in both); the true arm
is ``scale`` = 1.6 times heavier link by link (masses and inertias), with
viscous joint damping 0.1 N m s/rad.
"""

from pathlib import Path

from rsdac_drake import (RdacParams, SinusoidalTrajectory,
                         UnstructuredUncertainty)

MASSES = (3.0, 2.0, 0.4)
LENGTHS = (0.6, 0.5, 0.6)
ROTOR_INERTIA = 4.0e-5   # kg m², on the motor side
GEAR_RATIO = 30.0        # reflected: 900 × 4e-5 = 0.036 kg m² per joint


def _link(i: int, mass: float, length: float) -> str:
    izz = mass * length ** 2 / 12.0
    return f"""
  <link name="link{i}">
    <inertial>
      <origin xyz="{length / 2} 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{1e-4 * mass}" ixy="0" ixz="0" iyy="{izz}" iyz="0"
               izz="{izz}"/>
    </inertial>
  </link>"""


def _joint(i: int, parent: str, offset: float, damping: float,
           rotor_inertia: float) -> str:
    return f"""
  <joint name="joint{i}" type="revolute">
    <parent link="{parent}"/>
    <child link="link{i}"/>
    <origin xyz="{offset} 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="500" velocity="20"/>
    <dynamics damping="{damping}"/>
  </joint>
  <transmission type="SimpleTransmission" name="t{i}">
    <actuator name="motor{i}">
      <drake:rotor_inertia value="{rotor_inertia}"/>
      <drake:gear_ratio value="{GEAR_RATIO}"/>
    </actuator>
    <joint name="joint{i}"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>"""


def arm_urdf(name: str, scale=1.0, damping: float = 0.0,
             rotor_inertia: float = ROTOR_INERTIA, masses=MASSES,
             lengths=LENGTHS) -> str:
    """A planar vertical arm of uniform rods; ``scale`` multiplies each
    link's mass and inertia (a number, or one per link)."""
    scales = ([float(scale)] * len(masses) if isinstance(scale, (int, float))
              else [float(x) for x in scale])
    body = ['<?xml version="1.0"?>', f'<robot name="{name}" xmlns:drake="http://drake.mit.edu">',
            '  <link name="base"/>',
            '  <joint name="weld" type="fixed"><parent link="world"/>'
            '<child link="base"/></joint>']
    parent, offset = "base", 0.0
    for i, (mass, length, k) in enumerate(zip(masses, lengths, scales),
                                          start=1):
        body.append(_link(i, k * mass, length))
        body.append(_joint(i, parent, offset, damping, rotor_inertia))
        parent, offset = f"link{i}", length
    body.append("</robot>")
    return "\n".join(body)


def write_light_arm(folder, scale: float = 1.6,
                    rotor_inertia: float = ROTOR_INERTIA):
    """Writes arm3_nominal.urdf and arm3_true.urdf into ``folder``; returns
    their file:// URLs (nominal, true). ``rotor_inertia`` = 0 leaves the
    joints without reflected inertia (then the last link's inertia is
    small, and the continuous law stiff)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    nominal = folder / "arm3_nominal.urdf"
    true = folder / "arm3_true.urdf"
    nominal.write_text(arm_urdf("arm3_nominal",
                                rotor_inertia=rotor_inertia))
    true.write_text(arm_urdf("arm3_true", scale, damping=0.1,
                             rotor_inertia=rotor_inertia))
    return nominal.resolve().as_uri(), true.resolve().as_uri()


FOUR_LINK_MASSES = (3.5, 2.5, 1.0, 0.25)
FOUR_LINK_LENGTHS = (0.5, 0.45, 0.35, 0.3)
FOUR_LINK_SCALES = (1.2, 1.4, 1.7, 2.0)
FOUR_LINK_ROTOR_INERTIA = 2.0e-5  # reflected: 900 × 2e-5 = 0.018 kg m²


def write_four_link_arm(folder):
    """A second unseen arm: four links, the true arm's mass distributed
    differently from the model's (each link heavier by
    :data:`FOUR_LINK_SCALES`, the distal ones most), smaller reflected
    rotor inertias (0.018 kg m²). Writes arm4_nominal.urdf and
    arm4_true.urdf; returns their file:// URLs (nominal, true)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    urls = []
    for name, scale, damping in (("arm4_nominal", 1.0, 0.0),
                                 ("arm4_true", FOUR_LINK_SCALES, 0.1)):
        path = folder / f"{name}.urdf"
        path.write_text(arm_urdf(name, scale, damping=damping,
                                 rotor_inertia=FOUR_LINK_ROTOR_INERTIA,
                                 masses=FOUR_LINK_MASSES,
                                 lengths=FOUR_LINK_LENGTHS))
        urls.append(path.resolve().as_uri())
    return tuple(urls)


# The closed loop the sampled-law studies run on these arms
# (scripts/sampled_soak.py, scripts/sampled_remedies.py, docs/sampled.md):
# the gains with which the paper's sampled law runs away, a sinusoid per
# arm, viscous and Coulomb friction the model lacks, and a start off the
# trajectory.
STUDY_PARAMS = RdacParams(mu=4.0, k_a=30.0, lambda_r=10.0, lambda_u=10.0,
                          omega_r=0.01, omega_u=0.01, p=2, xi_alpha=0.05,
                          xi_beta=0.0)
LIGHT_ARM_TRAJECTORY = SinusoidalTrajectory(q0=[0.2, 0.4, -0.3],
                                            amplitude=[0.5, 0.6, 0.8],
                                            frequency=[0.2, 0.3, 0.45])
FOUR_LINK_TRAJECTORY = SinusoidalTrajectory(q0=[0.3, 0.2, -0.4, 0.3],
                                            amplitude=[0.4, 0.5, 0.6, 0.7],
                                            frequency=[0.15, 0.25, 0.35,
                                                       0.5])


def study_uncertainty(n: int) -> UnstructuredUncertainty:
    """T_u of the studies' loop on an ``n``-joint arm."""
    return UnstructuredUncertainty(n, viscous=0.3, coulomb=0.5)


def study_initial_error(n: int) -> list:
    """The studies' initial error: ±0.05 rad, alternating."""
    return [0.05 * (-1) ** i for i in range(n)]
