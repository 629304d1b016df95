// Samplers: sample i depends only on (seed, i); every sample lies in its region; the maps
// are measure-preserving (area/volume fractions); the quasi-random sequences have their
// defining stratification.
#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include <catch2/catch.hpp>

#include "cdpm/workspace/sampler.hpp"

namespace {

using cdpm::PoseSampler;
using cdpm::SamplingMethod;
using cdpm::Workspace;
using cdpm::WorkspaceRegion;
using Type = WorkspaceRegion::Type;

Workspace Crown(bool surface) {
  Workspace w;
  w.listed = true;
  w.region.type = Type::kCrown;
  w.region.center = {0, 0, 300};
  w.region.radius = 160;
  w.region.z_range = {140, 220};
  w.region.surface = surface;
  return w;
}

std::vector<Workspace> AllRegions() {
  std::vector<Workspace> all;
  Workspace box;
  box.region.type = Type::kBox;
  box.region.center = {1, 2, 3};
  box.region.size = {2, 4, 0.5};
  all.push_back(box);
  for (bool surface : {false, true}) {
    Workspace s;
    s.region.type = Type::kSphere;
    s.region.center = {0, -1, 5};
    s.region.radius = 2;
    s.region.surface = surface;
    all.push_back(s);
    all.push_back(Crown(surface));
  }
  Workspace cyl;
  cyl.region.type = Type::kCylinder;
  cyl.region.center = {3, 4, 0};
  cyl.region.radius = 1.5;
  cyl.region.z_range = {10, 12};
  all.push_back(cyl);
  Workspace rotating = box;  // a rigid body with orientation ranges
  rotating.orientation_fixed = false;
  rotating.angle_ranges << -0.1, 0.2, 3.0, 0.1, 0.2, 3.2;  // beta fixed at 0.2
  all.push_back(rotating);
  return all;
}

constexpr SamplingMethod kMethods[] = {SamplingMethod::kRandom, SamplingMethod::kSobol,
                                       SamplingMethod::kHalton, SamplingMethod::kGrid};

}  // namespace

TEST_CASE("samplers: sample i is a function of (seed, i) only", "[workspace]") {
  const cdpm::Vector6d base = cdpm::Vector6d::Zero();
  for (const Workspace& w : AllRegions()) {
    for (const SamplingMethod m : kMethods) {
      const PoseSampler a(w, base, 1000, 42, m), b(w, base, 1000, 42, m);
      // Backwards and interleaved, as another thread split would visit them.
      for (long i = a.size() - 1; i >= 0; i -= 7) CHECK(a.Sample(i) == b.Sample(i));
      if (m != SamplingMethod::kGrid) {
        const PoseSampler other(w, base, 1000, 43, m);
        CHECK(a.Sample(5) != other.Sample(5));  // the seed matters
        // The sample count does not change the samples.
        const PoseSampler longer(w, base, 5000, 42, m);
        CHECK(longer.Sample(999) == a.Sample(999));
      }
    }
  }
  CHECK(cdpm::HashUniform(1, 0, 0) != cdpm::HashUniform(1, 1, 0));
  CHECK(cdpm::HashUniform(1, 0, 0) != cdpm::HashUniform(1, 0, 1));
  CHECK(cdpm::HashUniform(1, 7, 2) == cdpm::HashUniform(1, 7, 2));
}

TEST_CASE("samplers: every sample lies in its region, angles in their ranges", "[workspace]") {
  const cdpm::Vector6d base = (cdpm::Vector6d() << 0, 0, 0, 0.0, 0.2, 0.0).finished();
  for (const Workspace& w : AllRegions()) {
    for (const SamplingMethod m : kMethods) {
      const PoseSampler s(w, base, 2000, 3, m);
      for (long i = 0; i < s.size(); ++i) {
        const cdpm::Vector6d q = s.Sample(i);
        INFO("region " << static_cast<int>(w.region.type) << " surface " << w.region.surface << " method "
                       << cdpm::ToString(m) << " sample " << i << ": " << q.transpose());
        REQUIRE(cdpm::RegionContains(w.region, q.head<3>(), 1e-9 * (1.0 + w.region.radius)));
        REQUIRE(cdpm::HorizontalRadius(w.region, q.head<3>()) <= cdpm::MaxHorizontalRadius(w.region) + 1e-9);
        if (w.orientation_fixed) {
          REQUIRE(q.tail<3>() == base.tail<3>());
        } else {
          for (int k = 0; k < 3; ++k) {
            REQUIRE(q(3 + k) >= w.angle_ranges(0, k));
            REQUIRE(q(3 + k) <= w.angle_ranges(1, k));
          }
        }
      }
    }
  }
  // RegionContains rejects what is outside.
  const Workspace crown = Crown(true);
  CHECK(cdpm::RegionContains(crown.region, {0, 0, 300 - 160}, 1e-6));  // the bottom point is in
  CHECK_FALSE(cdpm::RegionContains(crown.region, {0, 0, 460}, 1e-6));  // top of the sphere: out of band
  CHECK_FALSE(cdpm::RegionContains(crown.region, {0, 0, 180}, 1e-6));  // inside, not on the surface
  CHECK(cdpm::MaxHorizontalRadius(crown.region) ==
        Approx(std::sqrt(160.0 * 160.0 - 80.0 * 80.0)));  // 138.56 m
}

TEST_CASE("samplers: uniform in area and volume (Archimedes, the crown's cubic CDF)", "[workspace]") {
  // Crown surface: equal heights cut equal areas, so z is uniform on [140, 220]: 1/4 of the
  // samples below z = 160. Crown volume: the fraction below z = 160 is the segment volume
  // ratio, V(t) = pi (R^2 t - t^3 / 3) between t = -160 and t = -140 (t = z - 300).
  auto V = [](double t) { return 160.0 * 160.0 * t - t * t * t / 3.0; };
  const double volume_fraction = (V(-140) - V(-160)) / (V(-80) - V(-160));
  const long n = 20000;
  for (const SamplingMethod m : kMethods) {
    for (bool surface : {true, false}) {
      const PoseSampler s(Crown(surface), cdpm::Vector6d::Zero(), n, 9, m);
      long below = 0, east = 0;
      for (long i = 0; i < s.size(); ++i) {
        const cdpm::Vector6d q = s.Sample(i);
        below += q.z() < 160.0;
        east += q.x() > 0.0;
      }
      const double expect = surface ? 0.25 : volume_fraction;
      const double N = static_cast<double>(s.size());
      // Random: 5 binomial standard deviations (the seed is fixed, so this cannot flake);
      // the quasi-random and grid samplers are far closer.
      const double tol = 5.0 * std::sqrt(expect * (1.0 - expect) / N);
      INFO(cdpm::ToString(m) << " surface " << surface);
      CHECK(static_cast<double>(below) / N == Approx(expect).margin(tol));
      CHECK(static_cast<double>(east) / N == Approx(0.5).margin(5.0 * 0.5 / std::sqrt(N)));
    }
  }
}

TEST_CASE("samplers: Sobol' points are (0, m, 2)-nets and stratify every dimension", "[workspace]") {
  // First 2^10 points: one per dyadic interval in each of the 8 dimensions, and in dimensions
  // 1-2 one per elementary box of area 2^-10 of every shape (a (0, 2)-sequence).
  const int m = 10;
  const std::uint64_t N = 1u << m;
  for (int d = 0; d < cdpm::kSobolMaxDims; ++d) {
    std::set<std::uint32_t> cells;
    for (std::uint64_t i = 0; i < N; ++i) cells.insert(cdpm::SobolInteger(i, d) >> (32 - m));
    INFO("dimension " << d);
    CHECK(cells.size() == N);
  }
  for (int a = 0; a <= m; ++a) {
    std::set<std::pair<std::uint32_t, std::uint32_t>> boxes;
    for (std::uint64_t i = 0; i < N; ++i) {
      const std::uint32_t x = a == 0 ? 0 : cdpm::SobolInteger(i, 0) >> (32 - a);
      const std::uint32_t y = a == m ? 0 : cdpm::SobolInteger(i, 1) >> (32 - (m - a));
      boxes.insert({x, y});
    }
    INFO("boxes 2^-" << a << " x 2^-" << m - a);
    CHECK(boxes.size() == N);
  }
  // Known values: dimension 2 (Joe-Kuo m = 1) of points 1, 2, 3 is 1/2, 3/4, 1/4.
  CHECK(cdpm::SobolInteger(1, 1) == 0x80000000u);
  CHECK(cdpm::SobolInteger(2, 1) == 0xC0000000u);
  CHECK(cdpm::SobolInteger(3, 1) == 0x40000000u);
}

TEST_CASE("samplers: Halton radical inverses and the grid's cell centres", "[workspace]") {
  CHECK(cdpm::RadicalInverse(1, 2) == 0.5);
  CHECK(cdpm::RadicalInverse(2, 2) == 0.25);
  CHECK(cdpm::RadicalInverse(3, 2) == 0.75);
  CHECK(cdpm::RadicalInverse(1, 3) == Approx(1.0 / 3.0));
  CHECK(cdpm::RadicalInverse(5, 3) == Approx(7.0 / 9.0));  // 5 = 12_3 -> 0.21_3
  // Grid: a 2-D surface with 100 requested samples is a 10 x 10 grid of cell centres.
  const PoseSampler g(Crown(true), cdpm::Vector6d::Zero(), 100, 1, SamplingMethod::kGrid);
  REQUIRE(g.size() == 100);
  double u[6];
  g.UnitPoint(0, u);
  CHECK(u[0] == 0.05);
  CHECK(u[1] == 0.05);
  g.UnitPoint(99, u);
  CHECK(u[0] == 0.95);
  CHECK(u[1] == 0.95);
  // 101 requested: rounded up to 11 x 11.
  CHECK(PoseSampler(Crown(true), cdpm::Vector6d::Zero(), 101, 1, SamplingMethod::kGrid).size() == 121);
  // A fixed angle does not multiply the grid.
  Workspace w;
  w.region.type = Type::kBox;
  w.region.size = {1, 1, 1};
  w.orientation_fixed = false;
  w.angle_ranges << 0, 0, 0, 0, 0, 1;  // only gamma varies: 4 dimensions
  CHECK(PoseSampler(w, cdpm::Vector6d::Zero(), 81, 1, SamplingMethod::kGrid).size() == 81);
}
