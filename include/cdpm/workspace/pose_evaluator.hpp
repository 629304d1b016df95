#pragma once
/// @file
/// The workspace criteria at one pose (cdpm_workspace; docs/tools.md "cdpm_workspace"), for four
/// static models:
///  - straight: Yao et al. Eqs. 12-14 with massless straight cables and F of Eq. 13, i.e. the
///    whole weight of every cable (rho g times its chord) added to the load at the
///    end-effector: tau = A^+ F, the least 2-norm distribution, A the chord directions;
///  - straight_payload: the same without the cables' weight (F = gravity on the end-effector
///    plus the external wrench);
///  - parabolic: Yao's algorithm (Eqs. 1-14, Fig. 4): F of Eq. 13 with the parabola's length
///    l_i, tau = A^+ F, the horizontal tension H from tau at the end-effector (Eqs. 7-8), the
///    sag f (Eqs. 2, 4) and l_i (Eq. 6, in the project's form c + 8 f^2 X^2 / (3 c^3)),
///    repeated until l_i settles;
///  - catenary: the sag-consistent elastic catenaries of CatenaryInverseStatics: each cable
///    carries its own weight, the attachment tensions are the least 2-norm distribution for
///    their own directions.
///
/// Per pose: the tensions of that distribution at the attachments (Yao's sigma_i), tension
/// min and max and eta = max / min (Yao Eq. 16), the peak tension anywhere along any cable,
/// the stiffness, whether some distribution with every tension > min_tension exists, and a
/// pass flag per criterion of workspace.criteria:
///  - min_tension (0 when not given): every tension of the least-norm distribution > it
///    (Yao Eq. 15 for 0);
///  - max_tension_ratio: eta <= eta0 (Yao Eq. 17);
///  - max_tension / safety_factor: the peak tension of cable j <= min(max_tension,
///    breaking_load_j / safety_factor);
///  - min_stiffness: the stiffness >= it, where the stiffness is the smallest eigenvalue of the
///    (symmetric part of the) translational stiffness, or 1 / (d^T C d) along
///    stiffness_direction d, C the translational compliance; for a rigid body the
///    translational stiffness is the Schur complement with the rotations free.
///    K = K_elastic + geometric_stiffness.factor K_geometric as cdpm/statics/stiffness.hpp,
///    with k = EA / L_f (straight; Yao Eq. 20), EA / l_i (parabolic) or the catenary's
///    tangent stiffness.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"
#include "cdpm/statics/static_model.hpp"
#include "cdpm/workspace/catenary_statics.hpp"

namespace cdpm {

enum class WorkspaceModel { kStraight, kStraightPayload, kParabolic, kCatenary };
const char* ToString(WorkspaceModel m);
std::optional<WorkspaceModel> WorkspaceModelFromString(const std::string& s);
/// The models of a case's workspace section (workspace.cable_model, one or a list).
std::vector<WorkspaceModel> WorkspaceModelsOf(const Workspace& w);

/// Outcome of one pose. The numeric values are those of the per-pose CSV's `status` column.
enum class PoseStatus : std::uint8_t {
  kOk = 0,             ///< distribution computed, every tension > 0
  kSlack = 1,          ///< distribution computed, some tension <= 0 (eta undefined)
  kOutOfRange = 2,     ///< the model does not apply (cables cannot balance the load; parabola:
                       ///< a tension below what the cable's own weight needs)
  kNoSolution = 3,     ///< catenary: no sag-consistent least-norm distribution (near slack)
  kSolverFailure = 4,  ///< the numerics failed where a solution was expected
  kOverStrained = 5,   ///< some cable's peak strain T / EA exceeds its StrainLimit
                       ///< (cables/strain_limit.hpp): not a solution; tensions kept, not passed
};
inline constexpr int kNumPoseStatus = 6;
const char* ToString(PoseStatus s);

/// Bits of PoseResult::passed.
enum PoseCriterionBit : std::uint8_t {
  kPassMinTension = 1,
  kPassTensionRatio = 2,
  kPassMaxTension = 4,
  kPassStiffness = 8,
};

/// One evaluated pose: plain data of fixed size (sent between MPI ranks as bytes).
struct PoseResult {
  std::int64_t index = 0;                     ///< sample index
  double q[6] = {};                           ///< m, rad: x y z alpha beta gamma
  double radius = 0.0;                        ///< m, horizontal distance from the region's axis
  double tensions[kMaxWorkspaceCables] = {};  ///< N, attachment-end tensions (first n used)
  double tension_min = 0.0;                   ///< N
  double tension_max = 0.0;                   ///< N
  double tension_peak = 0.0;                  ///< N, largest tension anywhere along any cable
  double eta = 0.0;             ///< max / min; +inf when tension_min <= 0, NaN without a distribution
  double stiffness = 0.0;       ///< N/m; NaN when not computed
  std::int32_t iterations = 0;  ///< iterations of the model's solver (0 for straight)
  PoseStatus status = PoseStatus::kOk;
  std::uint8_t feasible = 0;  ///< some distribution with every tension > min_tension exists
  std::uint8_t passed = 0;    ///< PoseCriterionBit of the criteria met (bits of absent criteria set)
  std::uint8_t pass = 0;      ///< all criteria met
};

/// Per-thread working storage of PoseEvaluator::Evaluate (reused from pose to pose).
struct PoseScratch {
  CatenaryStaticsResult catenary;
};

class PoseEvaluator {
 public:
  /// @param c  the case (its workspace.criteria, effects and cables).
  /// @param stiffness  compute the stiffness even when no criterion needs it (the per-design
  ///   minimum stiffness); costs about as much as the straight-cable tensions.
  /// @throws cdpm::Error for more than kMaxWorkspaceCables cables or fewer cables than dof.
  PoseEvaluator(const Case& c, WorkspaceModel model, bool stiffness = true);

  /// Evaluates pose q = [x y z alpha beta gamma] into `out` (index, q and radius are left to
  /// the caller). No heap allocation except for more than one redundant cable (the existence
  /// test then uses the bounded tension distribution). Thread-safe.
  void Evaluate(const Vector6d& q, PoseResult& out, PoseScratch& scratch) const;
  /// As above with temporary storage (slower for the catenary: ~11 kB initialised per call).
  void Evaluate(const Vector6d& q, PoseResult& out) const;

  WorkspaceModel model() const { return model_; }
  int num_cables() const { return n_; }
  int dof() const { return dof_; }

  struct Data;  // the immutable model (src/workspace/pose_evaluator.cpp)

 private:
  WorkspaceModel model_;
  int n_ = 0, dof_ = 3;
  std::shared_ptr<const Data> data_;
  void (*kernel_)(const Data&, const Vector6d&, PoseResult&, PoseScratch*) = nullptr;
};

/// Whether tensions tau' with A tau' = A tau (= F) and t_min < tau'_j <= t_max exist, given one
/// solution tau (e.g. the least-norm one): exact for up to one redundant cable (the null space
/// is a line), the bounded method of DistributeTensions beyond (which may miss a feasible
/// distribution). A: dof x n. Allocation-free for n - rank(A) <= 1 and n <= 12.
bool TensionsFeasible(const Eigen::Ref<const Eigen::MatrixXd>& A,
                      const Eigen::Ref<const Eigen::VectorXd>& tau, double t_min, double t_max);

}  // namespace cdpm
