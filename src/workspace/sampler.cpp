#include "cdpm/workspace/sampler.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "cdpm/core/error.hpp"

namespace cdpm {

namespace {

constexpr double kPi = 3.14159265358979323846264338327950288;
constexpr double kTwoPi = 2.0 * kPi;

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Joe and Kuo (2008), new-joe-kuo-6.21201, dimensions 2..8: s, a, m_1..m_s.
struct SobolPolynomial {
  int s;
  unsigned a;
  std::array<std::uint32_t, 5> m;
};
constexpr SobolPolynomial kJoeKuo[kSobolMaxDims - 1] = {
    {1, 0, {1}},          {2, 1, {1, 3}},        {3, 1, {1, 3, 1}},        {3, 2, {1, 1, 1}},
    {4, 1, {1, 1, 3, 3}}, {4, 4, {1, 3, 5, 13}}, {5, 2, {1, 1, 5, 5, 17}},
};

struct SobolDirections {
  std::uint32_t v[kSobolMaxDims][32];
  SobolDirections() {
    for (int k = 0; k < 32; ++k) v[0][k] = 1u << (31 - k);
    for (int d = 1; d < kSobolMaxDims; ++d) {
      const SobolPolynomial& p = kJoeKuo[d - 1];
      for (int k = 0; k < 32; ++k) {
        if (k < p.s) {
          v[d][k] = p.m[static_cast<std::size_t>(k)] << (31 - k);
        } else {
          std::uint32_t x = v[d][k - p.s] ^ (v[d][k - p.s] >> p.s);
          for (int l = 1; l < p.s; ++l) {
            if ((p.a >> (p.s - 1 - l)) & 1u) x ^= v[d][k - l];
          }
          v[d][k] = x;
        }
      }
    }
  }
};
const SobolDirections kSobol;

constexpr int kHaltonBases[6] = {2, 3, 5, 7, 11, 13};

int RegionDims(const WorkspaceRegion& r) {
  using Type = WorkspaceRegion::Type;
  switch (r.type) {
    case Type::kBox:
      return 3;
    case Type::kSphere:
    case Type::kCrown:
      return r.surface ? 2 : 3;
    case Type::kCylinder:
      return 3;
  }
  return 3;
}

// Cells per dimension of the grid: the smallest m with m^k >= N for the k dimensions that vary.
long GridCells(long requested, int varying) {
  if (varying == 0) return 1;
  long m =
      std::max(1L, static_cast<long>(std::floor(std::pow(static_cast<double>(requested), 1.0 / varying))));
  auto power = [&](long base) {
    double p = 1.0;
    for (int k = 0; k < varying; ++k) p *= static_cast<double>(base);
    return p;
  };
  while (power(m) < static_cast<double>(requested)) ++m;
  while (m > 1 && power(m - 1) >= static_cast<double>(requested)) --m;
  return m;
}

}  // namespace

const char* ToString(SamplingMethod m) {
  switch (m) {
    case SamplingMethod::kRandom:
      return "random";
    case SamplingMethod::kSobol:
      return "sobol";
    case SamplingMethod::kHalton:
      return "halton";
    case SamplingMethod::kGrid:
      return "grid";
  }
  return "unknown";
}

std::optional<SamplingMethod> SamplingMethodFromString(const std::string& s) {
  for (const SamplingMethod m :
       {SamplingMethod::kRandom, SamplingMethod::kSobol, SamplingMethod::kHalton, SamplingMethod::kGrid}) {
    if (s == ToString(m)) return m;
  }
  return std::nullopt;
}

namespace {
std::uint64_t HashKey(std::uint64_t seed) { return SplitMix64(seed ^ 0x5DEECE66Dull); }
double HashUniformKeyed(std::uint64_t key, std::uint64_t i, int dim) {
  const std::uint64_t h =
      SplitMix64(SplitMix64(key + i) ^ (0xD1B54A32D192ED03ull * static_cast<std::uint64_t>(dim + 1)));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}
}  // namespace

double HashUniform(std::uint64_t seed, std::uint64_t i, int dim) {
  return HashUniformKeyed(HashKey(seed), i, dim);
}

double RadicalInverse(std::uint64_t i, int base) {
  const double inv = 1.0 / base;
  double f = inv, r = 0.0;
  while (i > 0) {
    r += f * static_cast<double>(i % static_cast<std::uint64_t>(base));
    i /= static_cast<std::uint64_t>(base);
    f *= inv;
  }
  return r;
}

std::uint32_t SobolInteger(std::uint64_t i, int dim) {
  CDPM_DEMAND(dim >= 0 && dim < kSobolMaxDims, "Sobol' dimension out of range");
  std::uint32_t x = 0;
  for (int k = 0; i != 0; ++k, i >>= 1) {
    if (i & 1u) x ^= kSobol.v[dim][k];
  }
  return x;
}

PoseSampler::PoseSampler(const Workspace& w, const Vector6d& base_pose, long requested, std::uint64_t seed,
                         SamplingMethod method)
    : region_(w.region),
      orientation_fixed_(w.orientation_fixed),
      angle_ranges_(w.angle_ranges),
      base_angles_(base_pose.tail<3>()),
      seed_(seed),
      method_(method) {
  if (requested <= 0)
    throw Error("", 0, "samples", "a positive number of samples", std::to_string(requested));
  key_ = HashKey(seed_);
  region_dims_ = RegionDims(region_);
  dims_ = region_dims_ + (orientation_fixed_ ? 0 : 3);
  size_ = requested;
  if (method_ == SamplingMethod::kGrid) {
    int varying = region_dims_;
    if (!orientation_fixed_) {
      for (int k = 0; k < 3; ++k) varying += angle_ranges_(1, k) > angle_ranges_(0, k) ? 1 : 0;
    }
    const long m = GridCells(requested, varying);
    double total = 1.0;
    for (int d = 0; d < dims_; ++d) {
      const bool fixed_angle =
          d >= region_dims_ && !(angle_ranges_(1, d - region_dims_) > angle_ranges_(0, d - region_dims_));
      grid_m_[d] = fixed_angle ? 1 : static_cast<int>(m);
      total *= grid_m_[d];
    }
    if (total > 4.0e18) throw Error("", 0, "samples", "a grid of at most 4e18 points", std::to_string(total));
    size_ = static_cast<long>(total);
  }
  if (method_ == SamplingMethod::kSobol && static_cast<double>(size_) > 4294967296.0) {
    throw Error("", 0, "samples", "at most 2^32 Sobol' samples", std::to_string(size_));
  }
  if (seed_ != 0) {
    for (int d = 0; d < kSobolMaxDims; ++d) {
      sobol_shift_[d] = static_cast<std::uint32_t>(
          SplitMix64(seed_ * 0x2545F4914F6CDD1Dull + static_cast<std::uint64_t>(d)) >> 32);
    }
    for (int d = 0; d < 6; ++d) halton_shift_[d] = HashUniform(seed_, 0xFFFFFFFFull, d);
  }
  if (region_.type == WorkspaceRegion::Type::kCrown) {
    crown_t_[0] = std::max(region_.z_range(0) - region_.center.z(), -region_.radius);
    crown_t_[1] = std::min(region_.z_range(1) - region_.center.z(), region_.radius);
  }
}

void PoseSampler::UnitPoint(long i, double* u) const {
  const auto ui = static_cast<std::uint64_t>(i);
  switch (method_) {
    case SamplingMethod::kRandom:
      for (int d = 0; d < dims_; ++d) u[d] = HashUniformKeyed(key_, ui, d);
      break;
    case SamplingMethod::kSobol:
      for (int d = 0; d < dims_; ++d) {
        // 32 bits of the point, the digital shift, then half a cell so that no point is 0.
        u[d] = (static_cast<double>(SobolInteger(ui, d) ^ sobol_shift_[d]) + 0.5) * 0x1.0p-32;
      }
      break;
    case SamplingMethod::kHalton:
      for (int d = 0; d < dims_; ++d) {
        double x = RadicalInverse(ui + 1, kHaltonBases[d]) + halton_shift_[d];
        if (x >= 1.0) x -= 1.0;
        u[d] = x;
      }
      break;
    case SamplingMethod::kGrid: {
      std::uint64_t rest = ui;
      // Last dimension varies fastest.
      for (int d = dims_ - 1; d >= 0; --d) {
        const auto m = static_cast<std::uint64_t>(grid_m_[d]);
        u[d] = (static_cast<double>(rest % m) + 0.5) / static_cast<double>(m);
        rest /= m;
      }
      break;
    }
  }
}

Vector6d PoseSampler::Sample(long i) const {
  double u[6];
  UnitPoint(i, u);
  return Map(u);
}

Vector6d PoseSampler::Map(const double* u) const {
  using Type = WorkspaceRegion::Type;
  const WorkspaceRegion& r = region_;
  Vector6d q;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  switch (r.type) {
    case Type::kBox:
      p = r.center + (Eigen::Vector3d(u[0], u[1], u[2]).array() - 0.5).matrix().cwiseProduct(r.size);
      break;
    case Type::kSphere: {
      const double ct = 1.0 - 2.0 * u[0];
      const double st = std::sqrt(std::max(0.0, 1.0 - ct * ct));
      const double phi = kTwoPi * u[1];
      const double rad = r.surface ? r.radius : r.radius * std::cbrt(u[2]);
      p = r.center + rad * Eigen::Vector3d(st * std::cos(phi), st * std::sin(phi), ct);
      break;
    }
    case Type::kCrown: {
      const double ta = crown_t_[0], tb = crown_t_[1], R = r.radius;
      double t;
      if (r.surface) {
        t = ta + (tb - ta) * u[0];
      } else {
        // Volume between heights: CDF G(t) = R^2 (t - ta) - (t^3 - ta^3) / 3, increasing on
        // [-R, R]; Newton from the linear guess, kept inside a shrinking bracket.
        auto G = [&](double x) { return R * R * (x - ta) - (x * x * x - ta * ta * ta) / 3.0; };
        const double target = u[0] * G(tb);
        double lo = ta, hi = tb;
        t = ta + (tb - ta) * u[0];
        for (int it = 0; it < 60; ++it) {
          const double g = G(t) - target;
          if (g > 0.0)
            hi = t;
          else
            lo = t;
          const double dg = R * R - t * t;
          double next = dg > 0.0 ? t - g / dg : 0.5 * (lo + hi);
          if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
          if (std::abs(next - t) <= 1e-15 * R) {
            t = next;
            break;
          }
          t = next;
        }
      }
      const double disc = std::sqrt(std::max(0.0, R * R - t * t));
      const double rho = r.surface ? disc : disc * std::sqrt(u[2]);
      const double phi = kTwoPi * u[1];
      p = Eigen::Vector3d(r.center.x() + rho * std::cos(phi), r.center.y() + rho * std::sin(phi),
                          r.center.z() + t);
      break;
    }
    case Type::kCylinder: {
      const double rho = r.radius * std::sqrt(u[0]);
      const double phi = kTwoPi * u[1];
      p = Eigen::Vector3d(r.center.x() + rho * std::cos(phi), r.center.y() + rho * std::sin(phi),
                          r.z_range(0) + (r.z_range(1) - r.z_range(0)) * u[2]);
      break;
    }
  }
  q.head<3>() = p;
  if (orientation_fixed_) {
    q.tail<3>() = base_angles_;
  } else {
    for (int k = 0; k < 3; ++k) {
      q(3 + k) = angle_ranges_(0, k) + (angle_ranges_(1, k) - angle_ranges_(0, k)) * u[region_dims_ + k];
    }
  }
  return q;
}

bool RegionContains(const WorkspaceRegion& r, const Eigen::Vector3d& p, double tol) {
  using Type = WorkspaceRegion::Type;
  const Eigen::Vector3d d = p - r.center;
  switch (r.type) {
    case Type::kBox:
      return (d.cwiseAbs() - 0.5 * r.size).maxCoeff() <= tol;
    case Type::kSphere:
      return r.surface ? std::abs(d.norm() - r.radius) <= tol : d.norm() <= r.radius + tol;
    case Type::kCrown: {
      const bool band = p.z() >= r.z_range(0) - tol && p.z() <= r.z_range(1) + tol;
      const bool ball = r.surface ? std::abs(d.norm() - r.radius) <= tol : d.norm() <= r.radius + tol;
      return band && ball;
    }
    case Type::kCylinder:
      return std::hypot(d.x(), d.y()) <= r.radius + tol && p.z() >= r.z_range(0) - tol &&
             p.z() <= r.z_range(1) + tol;
  }
  return false;
}

double HorizontalRadius(const WorkspaceRegion& r, const Eigen::Vector3d& p) {
  const double dx = p.x() - r.center.x(), dy = p.y() - r.center.y();
  return std::sqrt(dx * dx + dy * dy);  // not std::hypot: this is on every sample's path
}

double MaxHorizontalRadius(const WorkspaceRegion& r) {
  using Type = WorkspaceRegion::Type;
  switch (r.type) {
    case Type::kBox:
      return 0.5 * std::hypot(r.size.x(), r.size.y());
    case Type::kSphere:
      return r.radius;
    case Type::kCrown: {
      const double ta = std::max(r.z_range(0) - r.center.z(), -r.radius);
      const double tb = std::min(r.z_range(1) - r.center.z(), r.radius);
      if (ta <= 0.0 && tb >= 0.0) return r.radius;
      const double t = std::min(std::abs(ta), std::abs(tb));
      return std::sqrt(std::max(0.0, r.radius * r.radius - t * t));
    }
    case Type::kCylinder:
      return r.radius;
  }
  return 0.0;
}

}  // namespace cdpm
