<?xml version="1.0"?>
<package format="2">
  <name>rsdac_drake</name>
  <version>0.1.0</version>
  <description>
    Robot model files (URDF) for the rsdac_drake project: a planar two-link arm
    and a seven-joint KUKA LBR iiwa 14 arm, each in a nominal and a deliberately
    mismatched "true" version. Load with package://rsdac_drake/... after
    Parser.package_map().AddPackageXml(".../models/package.xml"). See docs/models.md.
  </description>
  <maintainer email="rsdac@example.com">rsdac_drake maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
