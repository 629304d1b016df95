#include "cdpm/workspace/design.hpp"

#include "cdpm/core/error.hpp"

namespace cdpm {

double NominalParameterValue(const Case& c, const std::string& parameter) {
  const TowerLayout& l = c.workspace.layout;
  if (parameter == "diameter" || parameter == "height") {
    if (!l.listed)
      throw Error(c.path, 0, "workspace.layout", "a tower layout for sweeping " + parameter, "none");
    return parameter == "diameter" ? l.diameter : l.height;
  }
  if (parameter == "cable_diameter") {
    const std::optional<double>& d = c.cable_types.front().diameter;
    if (!d)
      throw Error(c.path, 0, "cable_types." + c.cable_types.front().name + ".diameter", "a diameter", "none");
    return *d;
  }
  if (parameter == "mass") return c.end_effector.mass;
  throw Error(c.path, 0, "workspace.sweep." + parameter, "diameter, height, cable_diameter or mass",
              "'" + parameter + "'");
}

StudyPlan MakeStudyPlan(const Case& c, std::vector<WorkspaceModel> models) {
  StudyPlan plan;
  plan.models = models.empty() ? WorkspaceModelsOf(c.workspace) : std::move(models);
  for (const SweepAxis& axis : c.workspace.sweep) {
    plan.parameters.push_back(axis.parameter);
    plan.nominal_values.push_back(NominalParameterValue(c, axis.parameter));
  }
  for (const WorkspaceModel m : plan.models) plan.designs.push_back({m, plan.nominal_values, true});
  if (c.workspace.sweep.empty()) return plan;
  std::size_t points = 1;
  for (const SweepAxis& axis : c.workspace.sweep) points *= axis.values.size();
  for (const WorkspaceModel m : plan.models) {
    for (std::size_t p = 0; p < points; ++p) {
      Design d{m, std::vector<double>(plan.parameters.size()), false};
      std::size_t rest = p;
      for (std::size_t k = plan.parameters.size(); k-- > 0;) {  // last axis fastest
        const std::vector<double>& v = c.workspace.sweep[k].values;
        d.values[k] = v[rest % v.size()];
        rest /= v.size();
      }
      plan.designs.push_back(std::move(d));
    }
  }
  return plan;
}

Case ApplyDesign(const Case& base, const StudyPlan& plan, const Design& d) {
  Case c = base;
  if (d.nominal) return c;
  TowerLayout& l = c.workspace.layout;
  bool anchors = false;
  for (std::size_t k = 0; k < plan.parameters.size(); ++k) {
    const std::string& p = plan.parameters[k];
    const double v = d.values[k];
    if (p == "diameter") {
      l.diameter = v;
      anchors = true;
    } else if (p == "height") {
      l.height = v;
      anchors = true;
    } else if (p == "cable_diameter") {
      for (CableType& t : c.cable_types) {
        const double s = (v / *t.diameter) * (v / *t.diameter);  // area ratio
        t.EA *= s;
        t.rho *= s;
        if (t.breaking_load) *t.breaking_load *= s;
        t.diameter = v;
      }
    } else if (p == "mass") {
      c.end_effector.mass = v;
    }
  }
  if (anchors) {
    for (int j = 0; j < c.num_cables(); ++j) c.cables[j].anchor_W = TowerAnchor(l, j, l.diameter, l.height);
  }
  try {
    Validate(c);
  } catch (const Error& e) {
    std::string where;
    for (std::size_t k = 0; k < plan.parameters.size(); ++k) {
      where += (k ? ", " : "") + plan.parameters[k] + " = " + std::to_string(d.values[k]);
    }
    throw Error(base.path, 0, "workspace.sweep", "designs that make valid cases",
                "the design " + where + ": " + e.what());
  }
  return c;
}

}  // namespace cdpm
