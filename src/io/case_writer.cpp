#include "cdpm/io/case_writer.hpp"

#include <cstdio>
#include <filesystem>

#include <yaml-cpp/yaml.h>

#include "cdpm/core/error.hpp"
#include "cdpm/io/atomic_file.hpp"

namespace cdpm {

void WriteCaseWithChanges(const std::string& original_path, const std::vector<CaseChange>& changes,
                          const std::string& out_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(original_path);
  } catch (const YAML::Exception& e) {
    throw Error(original_path, e.mark.line + 1, "", "a readable case file", e.what());
  }
  std::string header = "# Written by cdpm_compare from " + original_path + " with:\n";
  for (const CaseChange& ch : changes) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "#   %s.%s = %.10g\n", ch.name.c_str(), ch.parameter.c_str(), ch.value);
    header += buf;
    if (ch.name == "EA" || ch.name == "rho") {
      for (auto it = root["cable_types"].begin(); it != root["cable_types"].end(); ++it) {
        it->second[ch.name] = it->second[ch.name].as<double>() * (1.0 + ch.value);
      }
    } else if (ch.name == "mass") {
      root["end_effector"]["mass"] = root["end_effector"]["mass"].as<double>() * (1.0 + ch.value);
    } else if (ch.name == "pose_offset_z") {
      for (auto cable : root["cables"]) {
        YAML::Node a = cable["anchor"];
        a[2] = a[2].as<double>() - ch.value;
      }
    } else if (ch.name == "inertia") {
      YAML::Node in = root["end_effector"]["inertia"];
      for (std::size_t k = 0; k < in.size(); ++k) in[k] = in[k].as<double>() * (1.0 + ch.value);
    } else if (ch.name == "initial_offset") {
      // initial_state.pose_offset component x, y or z.
      const int k = ch.parameter == "x" ? 0 : ch.parameter == "y" ? 1 : 2;
      if (!root["initial_state"] || !root["initial_state"].IsMap()) root["initial_state"] = YAML::Node(YAML::NodeType::Map);
      YAML::Node off = root["initial_state"]["pose_offset"];
      if (!off || !off.IsSequence()) {
        off = YAML::Node(YAML::NodeType::Sequence);
        const int dof = root["end_effector"]["type"] && root["end_effector"]["type"].as<std::string>() == "point_mass" ? 3 : 6;
        for (int i = 0; i < dof; ++i) off.push_back(0.0);
        root["initial_state"]["pose_offset"] = off;
      }
      off[k] = ch.value;
    } else {
      if (!root["effects"] || !root["effects"].IsMap()) root["effects"] = YAML::Node(YAML::NodeType::Map);
      YAML::Node effect = root["effects"][ch.name];
      if (ch.name == "transport_terms") {
        effect["enabled"] = ch.value > 0.5;
      } else if (ch.name == "external_wrench" && ch.parameter.size() > 2 && ch.parameter[ch.parameter.size() - 2] == '_') {
        // force_x .. torque_z: one component of the vector.
        const std::string vec = ch.parameter.substr(0, ch.parameter.size() - 2);
        const int k = ch.parameter.back() - 'x';
        if (!effect[vec] || !effect[vec].IsSequence()) {
          YAML::Node zero(YAML::NodeType::Sequence);
          for (int i = 0; i < 3; ++i) zero.push_back(0.0);
          effect[vec] = zero;
        }
        effect[vec][k] = ch.value;
      } else {
        effect[ch.parameter] = ch.value;
        // The drag candidate uses a cylinder's normal drag coefficient where none is given.
        if (ch.name == "aero_drag" && !effect["cable_cd"]) effect["cable_cd"] = 1.2;
      }
    }
  }
  // Relative paths (drive.lengths) stay valid only next to the original: make them absolute.
  if (root["drive"] && root["drive"]["lengths"]) {
    const std::filesystem::path p = root["drive"]["lengths"].as<std::string>();
    if (p.is_relative()) {
      root["drive"]["lengths"] =
          (std::filesystem::absolute(original_path).parent_path() / p).lexically_normal().string();
    }
  }
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << root;
  WriteFileAtomically(out_path, header + out.c_str() + "\n");
}

}  // namespace cdpm
