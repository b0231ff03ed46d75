"""An unseen four-joint arm as a new user would write it: no reflected rotor
inertia, a light wrist, a true copy carrying a 1 kg tool, joint position,
velocity and effort limits set.

A yaw joint (z), then shoulder, elbow and wrist pitch joints (axis y),
gravity −z. Links are rods along x; the wrist link is 0.3 kg with its
centre of mass 0.1 m out, so its inertia about its joint is
0.0009 + 0.3 × 0.1² = 0.0039 kg m² (the smallest diagonal entry of M₀).
The true arm is the same URDF plus a 1 kg point tool welded 0.2 m out on
the wrist link (true wrist inertia 0.0039 + 0.04 kg m²).
"""

from pathlib import Path

# (name, axis, mass, com x, Iyy/Izz about the com, length, effort, velocity,
#  lower, upper)
LINKS = (
    ("yaw", "0 0 1", 4.0, 0.0, 0.02, 0.0, 200.0, 3.0, -2.9, 2.9),
    ("shoulder", "0 1 0", 3.0, 0.2, 0.04, 0.4, 150.0, 3.0, -2.0, 2.0),
    ("elbow", "0 1 0", 1.5, 0.15, 0.012, 0.3, 60.0, 4.0, -2.5, 2.5),
    ("wrist", "0 1 0", 0.3, 0.1, 0.0009, 0.2, 30.0, 6.0, -2.0, 2.0),
)
WRIST_INERTIA = 0.0039
TOOL_MASS = 1.0


def arm_urdf(name: str, tool: bool = False, limits: bool = True,
             effort_scale: float = 1.0) -> str:
    """The arm's URDF; ``tool`` adds the 1 kg tool, ``effort_scale``
    multiplies every effort limit."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">',
             '  <link name="base"/>',
             '  <joint name="weld" type="fixed"><parent link="world"/>'
             '<child link="base"/></joint>']
    parent, offset = "base", 0.1
    for (joint, axis, mass, com, inertia, length, effort, velocity, lower,
         upper) in LINKS:
        link = f"{joint}_link"
        lines.append(f"""  <link name="{link}">
    <inertial>
      <origin xyz="{com} 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{inertia / 10}" ixy="0" ixz="0" iyy="{inertia}" iyz="0"
               izz="{inertia}"/>
    </inertial>
  </link>""")
        effort = effort * effort_scale
        limit = (f'<limit lower="{lower}" upper="{upper}" effort="{effort}" '
                 f'velocity="{velocity}"/>' if limits else
                 f'<limit effort="{effort}"/>')
        lines.append(f"""  <joint name="{joint}" type="revolute">
    <parent link="{parent}"/>
    <child link="{link}"/>
    <origin xyz="{offset} 0 0"/>
    <axis xyz="{axis}"/>
    {limit}
  </joint>
  <transmission type="SimpleTransmission" name="{joint}_transmission">
    <actuator name="{joint}_motor"/>
    <joint name="{joint}"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>""")
        parent, offset = link, length if length else 0.0
    if tool:
        lines.append(f"""  <link name="tool">
    <inertial>
      <mass value="{TOOL_MASS}"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
  <joint name="tool_weld" type="fixed">
    <parent link="wrist_link"/>
    <child link="tool"/>
    <origin xyz="0.2 0 0"/>
  </joint>""")
    lines.append("</robot>")
    return "\n".join(lines)


def write_light_wrist_arm(folder, limits: bool = True,
                          effort_scale: float = 1.0):
    """Writes arm4w_nominal.urdf and arm4w_true.urdf (with the tool) into
    ``folder``; returns their paths (nominal, true)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    nominal = folder / "arm4w_nominal.urdf"
    true = folder / "arm4w_true.urdf"
    nominal.write_text(arm_urdf("arm4w_nominal", limits=limits,
                                effort_scale=effort_scale))
    true.write_text(arm_urdf("arm4w_true", tool=True, limits=limits,
                             effort_scale=effort_scale))
    return nominal.resolve(), true.resolve()


def scenario_text(nominal, true, controllers: str, duration=0.5,
                  extra: str = "") -> str:
    """A scenario for the arm: gentle sinusoids about a bent pose."""
    return f"""
robot:
  nominal_model: {nominal}
  true_model: {true}
trajectory:
  q0: [0.0, 0.5, -0.8, 0.3]
  amplitude: [0.3, 0.2, 0.3, 0.4]
  frequency: [0.2, 0.25, 0.3, 0.4]
duration: {duration}
settle_time: 0.1
controllers:
{controllers}
{extra}
"""
