"""A user's own robot, unseen by the library: a planar three-link arm with a
light last link (0.3 kg), written as a URDF into a folder of the test's."""

from pathlib import Path

LINKS = [  # (mass kg, length m): rods, com at the middle
    (1.0, 0.5), (0.6, 0.4), (0.3, 0.2)]


def three_link_urdf(folder, name: str = "arm3.urdf", scale: float = 1.0
                    ) -> Path:
    """Writes the arm (masses times ``scale``) to ``folder / name``; returns
    the path. Joints pitch about y in a vertical plane, effort limit 50 N m."""
    parts = ['<?xml version="1.0"?>', '<robot name="arm3">',
             '  <link name="base"/>',
             '  <joint name="weld" type="fixed"><parent link="world"/>'
             '<child link="base"/></joint>']
    parent, offset = "base", 0.0
    for i, (mass, length) in enumerate(LINKS, 1):
        m = mass * scale
        inertia = m * length ** 2 / 12
        parts += [
            f'  <link name="l{i}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{m}"/><inertia ixx="1e-4" ixy="0" ixz="0" '
            f'iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>',
            f'  <joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="{offset} 0 0"/>'
            f'<axis xyz="0 1 0"/><limit effort="50" lower="-6" upper="6" '
            f'velocity="10"/></joint>',
            f'  <transmission type="SimpleTransmission" name="t{i}">'
            f'<actuator name="a{i}"/><joint name="j{i}"/></transmission>']
        parent, offset = f"l{i}", length
    parts.append("</robot>")
    path = Path(folder) / name
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path
