#pragma once
/// @file
/// Which effect is missing: the part of model-versus-measurement comparison that static tables
/// and time series share. The caller supplies the noise-whitened residuals of a case against the
/// measurement, r_i = (measured_i - model_i) / sigma_i over every measured cell, and a list of
/// candidates (an effect's parameter or a parameter correction, each "zero" at the case's own
/// value); this screens every candidate, refits the leaders, ranks them, states a verdict and,
/// optionally, adds the best ones stepwise.
///
///  - chi^2 = |r|^2; error = sqrt(chi^2 / N), 1.0 at the noise level.
///  - Screening: the candidate's whitened signature s = d(model)/dx / sigma at its base value by a
///    one-sided finite difference (one extra model evaluation), projected orthogonal to the
///    signatures of what has already been fitted (stepwise); the Lagrange-multiplier (score)
///    statistic is (s.r)^2 / |s|^2, the chi^2 drop a linear model would give. Where the slope at
///    the base value vanishes (a boolean effect, or a quadratic one) a probe at a finite value
///    replaces the derivative; a boolean's probe is its refit.
///  - Refit: leaders (by score) are refitted within their bounds, either by a grid and golden
///    section (cheap models) or by bounded Gauss-Newton with backtracking from the base value
///    (expensive models; converged when a step, taken or predicted, is below max(0.05,
///    sqrt(1e-6 chi^2)) standard errors); standard error 1 / |s| at the fit (the Gauss-Newton
///    curvature: chi^2 rises by 1 at one standard error when sigma is right).
///  - Global refit (expensive models, DiagnosisOptions::global_grid > 0): the score and
///    Gauss-Newton are local, and a large effect (a 30 % stiffness loss, metres of cable behind
///    the anchors, a wind load of tens of N) makes chi^2 far from quadratic over the range: its
///    score can rank it low and Gauss-Newton from the base value can stop in a local minimum.
///    Candidates flagged Candidate::global (the registry's structural effects and corrections)
///    are therefore refitted whatever their score, outside the max_refits cap: chi^2 on a coarse
///    grid of global_grid intervals over [lo, hi] (log-spaced when lo > 0 and hi / lo >= 100,
///    and over [1e-3 hi, hi] for a coefficient the case does not have, lo = base = 0; else
///    linear), plus the base value and the clamped linear estimate, and Gauss-Newton from
///    the best of those points (its Jacobian taken there); when the candidate is not a leader by
///    score and that point drops chi^2 by less than the leaders' screen, it is kept there (no
///    Gauss-Newton). About global_grid + 2 model runs each, up to ~8 more with Gauss-Newton, in
///    the first ranking (later stepwise rankings start from the joint fit of the steps and refit
///    their leaders locally). Other candidates keep the score screen and the cap: a loose screen
///    (refit everything with a score > 1) would cost a refit for most of the ~30 candidates of a
///    time series and catch none of the large effects, whose score is what misleads.
///  - Cheap stage (DiagnosisOptions::surrogate): a cheaper model of the same case screens and
///    fits the candidates it models, once a check on the record shows its signatures are the full
///    model's; only the best of its fits are refitted with the full model, the others are never
///    significant (see the option).
///  - Significant: delta chi^2 / inflation (see CandidateFit::inflation: the scatter the residual's
///    correlation puts along the candidate's signature, from its autocorrelation per series; 1 for
///    white residuals) above the 95 % point of chi^2(1), Bonferroni-corrected over the
///    candidates screened (times k at the k-th stepwise ranking, so that the whole stepwise
///    procedure keeps a 5 % chance of adding something that is not there). Stepwise, everything
///    added so far is refitted jointly (bounded Gauss-Newton) after each addition. Ranking: the
///    significant ones first, each group by delta chi^2 (equivalently BIC, every candidate having
///    one parameter).
///  - Confounding: the largest cos^2 between the candidate's signature and another's (and which),
///    and the fraction of its signature all the others together can absorb (R^2 of its
///    regression on theirs).
///  - Verdict: the leader's name, "none" when it is not significant, or "ambiguous" when a
///    differently named significant runner-up competes for the same signature (cos^2 > 0.5) and
///    the leader's delta chi^2 beats it by less than (inflation times) the significance threshold (the
///    likelihood ratio between the two is not as decisive as the one an effect needs against the noise); the
///    alternatives are all such rivals. Parameter corrections carry their parameter's name.
///  - Swaps (stepwise): forward selection keeps the first of two candidates with nearly the same
///    signature, chosen while other effects were still missing (an offset for a gain, damping
///    along x for damping about y). After the last step each step is tried against its two
///    closest rivals (cos^2 > 0.5 between first-ranking signatures) in the joint refit of all
///    steps and replaced by a rival that fits better (passes until none swaps, at most 3; a
///    swapped first step becomes the verdict); the steps' errors are then those of the first
///    k steps at their final values. A step whose removal (the others at their joint values) then
///    raises chi^2 by less than the significance threshold is dropped.
///  - Ambiguous steps (stepwise): a ranking whose verdict is "ambiguous" does not stop the
///    procedure (the other effects are still missing, and they are what can tell the rivals
///    apart): its leader is added, the rivals are kept with the step, and the next rankings go on.
///    After the swaps and drops each such rival is refitted jointly with the other steps in the
///    step's place; one that fits better takes the place, and the rivals whose chi^2 stays within
///    (inflation times) the significance threshold of the step's are its
///    DiagnosisStep::alternatives. The verdict is then the step that explains the most (the
///    largest rise of chi^2 when it alone is taken out of the final fit: the first step may
///    have been dropped or may explain less than a later one), or "ambiguous" with its
///    alternatives when that step still has some.

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace cdpm {

/// A candidate explanation: an effect's parameter (zero = off) or a parameter correction
/// (zero = as given). Values are absolute: `base` is the case's own value, [lo, hi] the bounds.
struct Candidate {
  std::string name;       ///< effect key (formats.md section 2) or parameter name (mass, EA, ...)
  std::string parameter;  ///< the effect's parameter, or relative_change / offset / a column name
  double lo = 0.0, hi = 0.0;
  bool is_parameter = false;
  bool discrete = false;  ///< boolean effect: values base (off) and hi (on) only
  double base = 0.0;      ///< the case's own value (the "zero" of the candidate)
  double step = 0.0;      ///< finite-difference step (0: 1e-4 of the range)
  /// apply() changes only what the sensors report, not the physics (sensor_bias, sensor_latency):
  /// evaluated through DiagnosisOptions::output_residuals when that is set.
  bool output_only = false;
  /// Refitted globally whatever its score (see the file comment and DiagnosisOptions::global_grid):
  /// EffectSpec::structural / CorrectionSpec::structural for the registry's candidates.
  bool global = false;
  /// Screened and first fitted on DiagnosisOptions::surrogate when that is set (EffectSpec::
  /// quasi_static / CorrectionSpec::quasi_static for the registry's candidates).
  bool surrogate = false;
  std::function<void(Case&, double)> apply;  ///< set the value on a case
};

/// Whitened residuals of a case against the measurement, in a fixed cell order.
struct ResidualSet {
  Eigen::VectorXd r;
  bool ok = true;  ///< false: the model could not be evaluated (solver failure)
  std::string message;
};
using ResidualFunction = std::function<ResidualSet(const Case&)>;

struct CandidateFit {
  std::string name, parameter;
  bool is_parameter = false;
  bool probe = false;     ///< the signature came from a probe (zero slope at the base value)
  bool refitted = false;  ///< false: screened only (value and delta chi^2 are linear estimates)
  /// The refit searched the whole range on a grid first (DiagnosisOptions::grid > 0, or a
  /// Candidate::global one with DiagnosisOptions::global_grid > 0).
  bool global = false;
  double score = 0.0;        ///< Lagrange-multiplier statistic at the base value (or the probe)
  double value = 0.0;        ///< fitted value (absolute)
  double stderr_ = 0.0;      ///< standard error of value (NaN for a boolean)
  double error_after = 0.0;  ///< normalised error with the candidate at its fitted value
  double delta_chi2 = 0.0;   ///< chi^2 drop against the current model
  double bic = 0.0;          ///< chi^2 + ln(N) (one parameter)
  bool significant = false;
  double confounding = 0.0;  ///< largest cos^2 between its signature and another candidate's
  std::string confounded_with;
  double absorbed = 0.0;  ///< R^2 of its signature on all the other signatures together
  /// The fit ended at a bound of the candidate's range (not its base value): the misfit is
  /// outside that candidate's model or range, and it is never the verdict by itself.
  bool at_bound = false;
  /// How much the correlation of the residual the fit leaves inflates the chi^2 scatter along
  /// this candidate's signature against white noise, s^T P s / s^T s >= 1 (P the residual's own
  /// autocorrelation per series, DiagnosisOptions::series; 1 without series). Significance is
  /// judged on delta_chi2 / inflation: the effective number of independent cells is N / inflation.
  double inflation = 1.0;
  /// Fitted on DiagnosisOptions::surrogate only (value, delta_chi2 and error_after are that
  /// model's estimates; the signature is its, also once refitted): never significant.
  bool surrogate = false;
  /// A global candidate (Candidate::global), not a leader, whose global search was not run: a
  /// leader's full-model refit explained the record to the noise (error <= 1.2,
  /// Diagnosis::explained_by), this one's signature is not within cos^2 0.5 of that leader's (it
  /// cannot be the leader's alternative) and its score on the residual that leader leaves is
  /// below the significance threshold (it explains nothing significant of the rest, to first
  /// order). Its value and delta chi^2 are the linear estimates.
  bool refit_skipped = false;
  /// A leader (not the first) whose Gauss-Newton refit stopped after its first step: the first
  /// leader's refit had explained the record (Diagnosis::explained_by) and Gauss-Newton's own
  /// prediction of this one's minimum stayed above twice that fit's chi^2 plus 100 significance
  /// thresholds (it can neither lead nor be named as the alternative). Value and delta chi^2 are
  /// where it stopped (delta chi^2 a lower bound); the standard error is the last Jacobian's.
  bool out_of_reach = false;
  /// Model runs of this candidate that failed in this ranking (the solver, or non-finite
  /// residuals): a failed screening run leaves a zero signature (it never leads), a failed grid
  /// point or trial step is left out. `failure`: the last one's value and message.
  int failed_runs = 0;
  std::string failure;
  Eigen::VectorXd signature;       ///< whitened d(model)/dx at the base value (the probe's secant)
  Eigen::VectorXd residual_after;  ///< whitened residuals at the fit (refitted ones only)
  /// Whitened d(model)/dx at the fit when the refit took one there (else empty); the
  /// out-of-sample refit of a single step starts from it.
  Eigen::VectorXd jacobian;
};

/// Stepwise: a rival for a step's signature that the data cannot tell from it (see the file
/// comment, "Ambiguous steps"), at its joint refit with the other steps in the step's place.
struct StepAlternative {
  std::string name, parameter;
  double value = 0.0, stderr_ = 0.0;
  double error = 0.0;  ///< all the steps with this one in the step's place
};

struct DiagnosisStep {
  std::string name, parameter;
  bool is_parameter = false;
  double value = 0.0, stderr_ = 0.0, error = 0.0;  ///< error after adding it
  /// Stepwise: the candidate this step was added as, when a rival for the same signature later
  /// fitted better in its place (name.parameter; empty: never swapped).
  std::string replaced;
  /// Stepwise: what the data cannot tell from this step (empty: it is decided).
  std::vector<StepAlternative> alternatives;
  /// Stepwise: how much chi^2 rises when this step alone is taken out of the final fit (the others at their
  /// joint values; one step: the baseline's chi^2 minus the fit's). The verdict is the step with
  /// the largest.
  double removal_delta_chi2 = NAN;
};

struct DiagnosisOptions {
  std::vector<std::string> candidates;  ///< names to screen; empty = all
  bool stepwise = false;
  /// > 0: refit by a grid of this many intervals + golden section (cheap models);
  /// 0: bounded Gauss-Newton (expensive models).
  int grid = 0;
  /// grid == 0: candidates with Candidate::global are refitted by a coarse grid of this many
  /// intervals over their range, then Gauss-Newton from its best point, whatever their score and
  /// beyond max_refits (see the file comment); 0: off (local refits only).
  int global_grid = 6;
  /// Global refits also by continuation in record length (time series, whose cells are
  /// sample-major): the grid's best point on the first 1/8 of the cells, Gauss-Newton on 1/8, 1/4,
  /// 1/2, all; kept when it ends lower. Finds a frequency-shifting parameter whose chi^2 over the
  /// whole record has basins narrower than the grid's spacing (one per cycle of phase drift).
  /// Only for global refits left above error 1.2, and only when no refit of the ranking reached
  /// error 1.2 (one that explains the record to the noise leaves nothing for them to find).
  bool continuation = false;
  /// Leaders refitted per ranking: those with a score of at least leader_fraction times the
  /// significance threshold, at most max_refits of them (< 0: all), at least min_refits.
  double leader_fraction = 0.2;
  int max_refits = 6, min_refits = 2;
  int max_steps = 5;  ///< stepwise: most effects added
  /// Threads for the candidates' model runs (0: all cores). The ResidualFunction is called
  /// concurrently and must be thread-safe (output_residuals too; set_physics is not).
  int threads = 1;
  std::function<void(const std::string&)> progress;
  /// Optional shortcut for output_only candidates: set_physics(current) is called before the
  /// candidates are evaluated on `current`, and output_residuals(k) is then used for cases k
  /// that differ from it in output-side effects only (a time series reuses the simulation).
  std::function<void(const Case&)> set_physics;
  ResidualFunction output_residuals;
  /// Optional: a cheaper model of the same case (cdpm_compare: the quasi_static scheme), whitened
  /// against the same cells. Candidate::surrogate ones are screened, and their leaders that are
  /// not Candidate::global refitted (Gauss-Newton), on r0 + s(k) - s(current), r0 the full model's
  /// residuals at the
  /// current model and s this function: only the change a candidate makes comes from the cheap
  /// model (an additive correction, exact to first order where the two models' responses to it
  /// agree). Checked on every ranking first: the full model's signatures of the max(2, threads)
  /// surrogate candidates with the largest score against the surrogate's (Diagnosis::
  /// surrogate_fidelity, 2 full runs); below cos^2 0.9 (or norms 1.5x apart) the surrogate
  /// candidates are screened again on the full model and the ranking goes on without it. When it
  /// is used, those fits are CandidateFit::surrogate, never significant; the leaders by score that
  /// it does not model get their linear estimate only. Global candidates keep their global refit
  /// on the full model (its signature taken again there): far from the case's value the
  /// surrogate's chi^2 is not the full model's even where the signatures agree at it. Then the best of these
  /// cheap estimates by delta chi^2 are refitted with the full model (from the estimate's value, Gauss-Newton
  /// there), in rounds of `threads` (at least 2), while the next estimate is above half the significance
  /// threshold and within max(2 x the threshold, 25 %) of the best full-model delta chi^2 of the ranking so
  /// far (it could lead or rival the leader), at most surrogate_refits. Empty: every candidate on the full
  /// model. Called concurrently.
  ResidualFunction surrogate;
  int surrogate_refits = 6;
  /// Optional: the whitened change of the model on refinement (NumericsEstimate::signature), in
  /// the residuals' cell order. It competes in every ranking as the pseudo-candidate
  /// "discretisation" (parameter "fraction": how much of that change the residual holds, fitted
  /// linearly within [0, 3], no model runs). It is never a step: when it leads, or rivals the
  /// leader as "ambiguous" would, the verdict is "none" and Diagnosis::numerics_limited is set.
  Eigen::VectorXd numerical_signature;
  /// Optional, in place of numerical_signature: computes it on a thread of its own, beside the
  /// first ranking's screening and refits (the refined model run is long and has one thread);
  /// each ranking waits for it before its decision. An empty result: no pseudo-candidate.
  std::function<Eigen::VectorXd()> numerics;
  /// Optional, one flag per residual cell (1 = held out): out-of-sample check of the steps. The
  /// steps are refitted jointly on the other cells only and must lower the error on the held-out
  /// ones (Diagnosis::holdout_error_*); when they do not, the verdict is "none".
  std::vector<char> holdout;
  /// Optional, one series index per residual cell (a time series: its channel), the cells of a
  /// series in time order: residuals are not white when the model is imperfect, and each
  /// candidate's delta chi^2 is judged against the autocovariance of the residual it leaves
  /// (CandidateFit::inflation). Empty: the cells are taken as independent.
  std::vector<int> series;
};

struct Diagnosis {
  double chi2 = 0.0;
  int n = 0;                          ///< measured cells
  double error = 0.0;                 ///< baseline normalised error
  Eigen::VectorXd residual;           ///< baseline whitened residuals
  std::vector<CandidateFit> ranking;  ///< first ranking, most explanatory first
  std::string verdict;                ///< candidate name, "none" or "ambiguous"
  std::vector<std::string> alternatives;
  std::vector<DiagnosisStep> steps;     ///< additions (one, or several in stepwise mode)
  Case fitted;                          ///< the case with the steps applied
  Eigen::VectorXd residual_after;       ///< whitened residuals of `fitted`
  double significance_threshold = 0.0;  ///< delta chi^2 needed
  int model_evaluations = 0;
  int surrogate_evaluations = 0;  ///< runs of DiagnosisOptions::surrogate
  /// DiagnosisOptions::surrogate, first ranking: the smallest cos^2 between the surrogate's and the
  /// full model's signatures of its probes (the surrogate candidates with the largest score; 0
  /// also when their norms differ by more than 1.5x), which they are, and whether it was used
  /// (cos^2 >= 0.9; else every candidate ran on the full model). NaN: no surrogate.
  double surrogate_fidelity = NAN;
  std::string surrogate_probes;
  bool surrogate_used = false;
  /// First ranking: the leader whose full-model refit explained the record to the noise (error
  /// <= 1.2; the one with the largest delta chi^2 of them; name.parameter, empty: none did) before
  /// the global searches of the others, and how many of those it made unnecessary
  /// (CandidateFit::refit_skipped).
  std::string explained_by;
  int refit_skipped = 0;
  /// Candidates' model runs that failed, over every ranking (CandidateFit::failed_runs).
  int failed_runs = 0;
  /// The misfit (or the rest of it, stepwise) is what refinement of the model itself changes:
  /// no effect named for it (see DiagnosisOptions::numerical_signature).
  bool numerics_limited = false;
  /// The leader's fit is at a bound of its range (its name): no verdict (see CandidateFit::at_bound).
  std::string bound_limited;
  /// DiagnosisOptions::holdout: error (as `error`) over the held-out cells of the baseline and of
  /// the steps refitted without them; NaN when there was no holdout or no step.
  double holdout_error_before = NAN, holdout_error_after = NAN;
  int holdout_cells = 0;
  bool holdout_rejected = false;  ///< the steps did not lower the held-out error: verdict "none"
};

/// A candidate (see Candidate) in one call.
Candidate MakeCandidate(std::string name, std::string parameter, double lo, double hi, bool is_parameter,
                        double base, std::function<void(Case&, double)> apply);

/// The candidates of the effect registry (every effect whose entry is fitted by this kind of
/// comparison: EffectSpec::compared, EffectSpec::fit) in registry order, then the corrections of
/// the correction registry. Each apply is SetEffectValue / CorrectionSpec::apply, the change
/// WriteCaseWithChanges makes for the same name and parameter.
std::vector<Candidate> RegistryCandidates(const Case& c, const FitContext& ctx);

/// The parameter corrections static and dynamic comparisons share, relative to the case `c`
/// as given: EA, rho (every cable type scaled by 1 + x), mass (scaled by 1 + x) and
/// pose_offset_z (the rig's true positions sit x above the modelled ones: anchors lowered by x,
/// within +-5 % of `span`, the rig's size in m).
std::vector<Candidate> ParameterCandidates(const Case& c, double span);

/// Candidates whose name is in `names` (all when empty). @throws cdpm::Error for an unknown name.
std::vector<Candidate> SelectCandidates(const std::vector<Candidate>& all,
                                        const std::vector<std::string>& names);

/// The 1 - alpha point of chi^2(1) with alpha = 0.05 / candidates (Bonferroni).
double SignificanceThreshold(int candidates);

/// @throws cdpm::Error (kBadInput) when a whitened residual is not finite or their sum of
/// squares overflows (measured values far off the model's scale, a noise level near zero):
/// such a comparison has no error and no verdict.
void CheckFiniteResiduals(const Eigen::VectorXd& r);

/// Screens, refits, ranks, decides.
/// @throws cdpm::Error (kSolverFailure) if the case itself cannot be evaluated, (kBadInput) if
///   its residuals are not finite (CheckFiniteResiduals) or a name in opt.candidates is unknown.
Diagnosis Diagnose(const Case& c, const std::vector<Candidate>& candidates, const ResidualFunction& residuals,
                   const DiagnosisOptions& opt);

}  // namespace cdpm
