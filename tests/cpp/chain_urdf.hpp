// A serial chain of n revolute joints as a URDF file, for the tests of arm sizes no URDF in example-robot-data has.
#pragma once

#include <fstream>
#include <string>

namespace mpic_test {

/// Writes an n-joint chain (axes z, y, z, y, ...; links 0.15 m, 1 kg) to `path` and returns it.
inline std::string chainUrdf(const std::string& path, int n) {
  std::ofstream f(path);
  const auto inertial = R"(<inertial><mass value="1"/><origin xyz="0 0 0.075"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.002"/></inertial>)";
  f << "<robot name=\"chain\"><link name=\"base\"/>";
  for (int i = 0; i < n; ++i) {
    const char* axis = i % 2 == 0 ? "0 0 1" : "0 1 0";
    f << "<link name=\"l" << i << "\">" << inertial << "</link>";
    f << "<joint name=\"j" << i << "\" type=\"revolute\"><parent link=\""
      << (i == 0 ? "base" : "l" + std::to_string(i - 1)) << "\"/><child link=\"l" << i << "\"/><origin xyz=\"0 0 "
      << (i == 0 ? 0.1 : 0.15) << "\"/><axis xyz=\"" << axis
      << "\"/><limit lower=\"-2.9\" upper=\"2.9\" effort=\"50\" velocity=\"2\"/></joint>";
  }
  f << "<link name=\"tool\"/><joint name=\"flange\" type=\"fixed\"><parent link=\"l" << n - 1
    << "\"/><child link=\"tool\"/><origin xyz=\"0 0 0.1\"/></joint></robot>";
  return path;
}

}  // namespace mpic_test
