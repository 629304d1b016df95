#include "cdpm/io/case_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <variant>

#include <yaml-cpp/yaml.h>

#include "cdpm/core/error.hpp"
#include "cdpm/io/atomic_file.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace cdpm {
namespace {

template <class Derived>
YAML::Node FlowList(const Eigen::DenseBase<Derived>& v) {
  YAML::Node list(YAML::NodeType::Sequence);
  for (Eigen::Index k = 0; k < v.size(); ++k) list.push_back(static_cast<double>(v(k)));
  list.SetStyle(YAML::EmitterStyle::Flow);
  return list;
}

/// One listed effect as the reader reads it back (EffectSpec::params say the keys and kinds).
YAML::Node EmitEffect(const EffectSpec& spec, const EffectFields& f, bool per_type) {
  YAML::Node node(YAML::NodeType::Map);
  for (std::size_t i = 0; i < spec.params.size(); ++i) {
    const EffectParam& p = spec.params[i];
    if (per_type && !p.per_type) continue;
    const EffectField& field = f.params[i];
    if (const auto* num = std::get_if<double*>(&field)) {
      node[p.key] = **num;
    } else if (const auto* flag = std::get_if<bool*>(&field)) {
      node[p.key] = **flag;
    } else if (const auto* vec = std::get_if<Eigen::Vector3d*>(&field)) {
      node[p.key] = FlowList(**vec);
    } else if (const auto* dir = std::get_if<std::optional<Eigen::Vector3d>*>(&field)) {
      if (**dir) node[p.key] = FlowList(***dir);
    } else if (const auto* cables = std::get_if<std::vector<std::pair<int, double>>*>(&field)) {
      for (const auto& [j, value] : **cables) node["L" + std::to_string(j + 1)] = value;
    } else if (const auto* columns = std::get_if<std::vector<std::pair<std::string, double>>*>(&field)) {
      for (const auto& [column, value] : **columns) node[column] = value;
    }
  }
  return node;
}

/// The listed effects of one place (case-wide or a cable type's), in registry order.
template <class Owner>
YAML::Node EmitEffects(const Owner& owner, bool per_type) {
  Owner copy = owner;  // FieldsOf hands out pointers into a mutable object
  YAML::Node node(YAML::NodeType::Map);
  for (const EffectSpec& spec : EffectRegistry()) {
    if (per_type && !spec.cable_fields) continue;
    const EffectFields f = FieldsOf(spec, copy);
    if (IsListed(f)) node[spec.key] = EmitEffect(spec, f, per_type);
  }
  return node;
}

/// The effects sections and every parameter a correction can change, from the fitted model:
/// what is written is what the candidates applied, including what they cleared.
void WriteModel(YAML::Node& root, const Case& original, const Case& fitted) {
  root["effects"] = EmitEffects(fitted.effects, /*per_type=*/false);
  for (std::size_t i = 0; i < fitted.cable_types.size(); ++i) {
    const CableType& t = fitted.cable_types[i];
    YAML::Node type = root["cable_types"][t.name];
    const YAML::Node effects = EmitEffects(t.effects, /*per_type=*/true);
    if (effects.size() > 0) {
      type["effects"] = effects;
    } else if (type["effects"]) {
      type.remove("effects");
    }
    if (t.EA != original.cable_types[i].EA) type["EA"] = t.EA;
    if (t.rho != original.cable_types[i].rho) type["rho"] = t.rho;
  }
  const EndEffector& ee = fitted.end_effector;
  if (ee.mass != original.end_effector.mass) root["end_effector"]["mass"] = ee.mass;
  if (ee.inertia_B != original.end_effector.inertia_B) {
    const Eigen::Matrix3d& I = ee.inertia_B;
    Eigen::VectorXd v = I.diagonal();
    if (root["end_effector"]["inertia"].size() == 6) {
      v.resize(6);
      v << I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2);
    }
    root["end_effector"]["inertia"] = FlowList(v);
  }
  if (ee.com_B != original.end_effector.com_B) root["end_effector"]["com"] = FlowList(ee.com_B);
  for (int j = 0; j < fitted.num_cables(); ++j) {
    // A fitted case-wide pulley clears the per-cable ones (SetEffectValue).
    YAML::Node cable = root["cables"][static_cast<std::size_t>(j)];
    if (!fitted.cables[j].pulley.listed && cable["pulley"]) cable.remove("pulley");
    if (fitted.cables[j].anchor_W != original.cables[j].anchor_W) {
      root["cables"][static_cast<std::size_t>(j)]["anchor"] = FlowList(fitted.cables[j].anchor_W);
    }
  }
  if (fitted.initial_state.pose_offset != original.initial_state.pose_offset) {
    if (!root["initial_state"] || !root["initial_state"].IsMap()) {
      root["initial_state"] = YAML::Node(YAML::NodeType::Map);
    }
    root["initial_state"]["pose_offset"] = FlowList(fitted.initial_state.pose_offset.head(fitted.dof()));
  }
}

}  // namespace

void WriteCaseWithChanges(const std::string& original_path, const std::vector<CaseChange>& changes,
                          const std::string& out_path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(original_path);
  } catch (const YAML::Exception& e) {
    throw Error(original_path, e.mark.line + 1, "", "a readable case file", e.what());
  }
  const Case original = LoadCase(original_path);
  Case fitted = original;
  std::string header = "# Written by cdpm_compare from " + original_path + " with:\n";
  for (const CaseChange& ch : changes) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "#   %s.%s = %.10g\n", ch.name.c_str(), ch.parameter.c_str(), ch.value);
    header += buf;
    // The same change a candidate's apply makes (compare/diagnosis.hpp): one definition, the registry's.
    ApplyChange(fitted, original, ch.name, ch.parameter, ch.value);
  }
  WriteModel(root, original, fitted);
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
