// Elastic catenary against independent reference values from MoorPy (NREL's mooring
// library, moorpy.Catenary.catenary), freely hanging cables without seabed contact.
// Data: data/reference/moorpy_catenary.csv, made by scripts/reference/moorpy_catenary.py
// (its '#' header records the MoorPy version, the call, the conventions and the grid).

#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cdpm/cables/cable_span.hpp"

namespace {

/// One row: inputs X, Z, L, EA, w and MoorPy's H, V_A, V_B (the tension components at A
/// and at B, horizontal A->B and vertical up, V_B - V_A = w L).
struct MoorpyRow {
  double X = 0.0, Z = 0.0, L = 0.0, EA = 0.0, w = 0.0;
  double H = 0.0, V_A = 0.0, V_B = 0.0;
  std::size_t line = 0;  ///< line number in the CSV, for messages
};

std::vector<MoorpyRow> LoadMoorpyRows(const std::string& path) {
  std::ifstream in(path);
  INFO("reading " << path);
  REQUIRE(in.good());
  std::vector<MoorpyRow> rows;
  std::string text;
  std::size_t line = 0;
  bool header_seen = false;
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.empty() || text.front() == '#') continue;
    if (!header_seen) {  // the first non-comment line names the columns
      REQUIRE(text == "X,Z,L,EA,w,H,V_A,V_B");
      header_seen = true;
      continue;
    }
    std::vector<double> v;
    std::stringstream fields(text);
    std::string field;
    while (std::getline(fields, field, ',')) v.push_back(std::stod(field));
    INFO("line " << line << ": " << text);
    REQUIRE(v.size() == 8);
    MoorpyRow r;
    r.X = v[0];
    r.Z = v[1];
    r.L = v[2];
    r.EA = v[3];
    r.w = v[4];
    r.H = v[5];
    r.V_A = v[6];
    r.V_B = v[7];
    r.line = line;
    rows.push_back(r);
  }
  REQUIRE(header_seen);
  return rows;
}

}  // namespace

TEST_CASE("SolveCatenary matches MoorPy's elastic catenary (no seabed contact)", "[cables]") {
  const std::vector<MoorpyRow> rows =
      LoadMoorpyRows(std::string(CDPM_DATA_DIR) + "/reference/moorpy_catenary.csv");
  REQUIRE(rows.size() >= 150);

  constexpr double kForceTol = 1e-6;     // relative to the tension magnitude at that end
  constexpr double kIdentityTol = 1e-9;  // relative, for identities within one solution
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d e_h = Eigen::Vector3d::UnitX();

  double worst = 0.0;
  std::size_t worst_line = 0;
  double worst_identity = 0.0;
  std::size_t n_ok = 0;
  // CHECK rather than REQUIRE inside the loop: every failing row is reported (with its CSV
  // line) and the worst difference is still printed; any failed CHECK fails the test.
  for (const MoorpyRow& r : rows) {
    INFO("csv line " << r.line << ": X=" << r.X << " Z=" << r.Z << " L=" << r.L << " EA=" << r.EA
                     << " w=" << r.w << "  MoorPy H=" << r.H << " V_A=" << r.V_A << " V_B=" << r.V_B);
    cdpm::CableSpan span;
    span.p_A = Eigen::Vector3d::Zero();
    span.p_B = Eigen::Vector3d(r.X, 0.0, r.Z);
    span.up = up;
    span.L = r.L;
    span.EA = r.EA;
    span.w = r.w;

    const cdpm::CableSolution sol = cdpm::SolveCatenary(span);
    INFO("status " << cdpm::ToString(sol.status) << ", iterations " << sol.iterations << "; cdpm H=" << sol.H
                   << " V_A=" << sol.V_A << " V_B=" << sol.V_B);
    CHECK(sol.status == cdpm::CableStatus::kOk);
    if (sol.status != cdpm::CableStatus::kOk) continue;
    ++n_ok;

    // Against MoorPy, relative to the tension magnitude at the end concerned (H: the
    // smaller of the two end tensions).
    const double T_A = std::hypot(r.H, r.V_A);
    const double T_B = std::hypot(r.H, r.V_B);
    const double d_H = std::abs(sol.H - r.H) / std::min(T_A, T_B);
    const double d_VA = std::abs(sol.V_A - r.V_A) / T_A;
    const double d_VB = std::abs(sol.V_B - r.V_B) / T_B;
    CHECK(d_H <= kForceTol);
    CHECK(d_VA <= kForceTol);
    CHECK(d_VB <= kForceTol);
    const double d = std::max({d_H, d_VA, d_VB});
    if (d > worst) {
      worst = d;
      worst_line = r.line;
    }

    // Identities of the solution itself.
    CHECK(sol.L_free == Approx(r.L).epsilon(1e-15));  // no extra_length here
    const double wL = r.w * sol.L_free;
    // V_B - V_A = w L_free; relative to the operands' size (a difference of two large
    // vertical components cannot be exact relative to a small w L).
    const double v_scale = std::max({wL, std::abs(sol.V_A), std::abs(sol.V_B)});
    const double d_w = std::abs((sol.V_B - sol.V_A) - wL) / v_scale;
    CHECK(d_w <= kIdentityTol);
    CHECK((sol.e_h - e_h).norm() <= kIdentityTol);
    const Eigen::Vector3d f_A = sol.H * sol.e_h + sol.V_A * up;
    const Eigen::Vector3d f_B = -(sol.H * sol.e_h + sol.V_B * up);
    const double d_fA = (sol.f_A - f_A).norm() / f_A.norm();
    const double d_fB = (sol.f_B - f_B).norm() / f_B.norm();
    CHECK(d_fA <= kIdentityTol);
    CHECK(d_fB <= kIdentityTol);
    CHECK(sol.tension_A == Approx(sol.f_A.norm()).epsilon(kIdentityTol));
    CHECK(sol.tension_B == Approx(sol.f_B.norm()).epsilon(kIdentityTol));
    worst_identity = std::max({worst_identity, d_w, d_fA, d_fB});
  }

  WARN("MoorPy comparison: " << n_ok << " of " << rows.size() << " rows solved; worst relative difference "
                             << worst << " (csv line " << worst_line << "), worst identity residual "
                             << worst_identity);
}
