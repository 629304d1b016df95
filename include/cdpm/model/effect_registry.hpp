#pragma once
/// @file
/// The effect registry: one table entry per effect of formats.md section 2 says everything the
/// library needs to know about it besides its physics: its key, its parameters (key, kind,
/// unit, range, required or not), where it may be given (case-wide `effects` and/or
/// `cable_types.NAME.effects`), which subsystems model it, and what cdpm_compare may fit. The
/// case reader, Validate, ResolveCableEffects, the compare candidates, WriteCaseWithChanges,
/// the cdpm_static "not modelled by the statics" note and docs/effects.md all walk this table.
///
/// Adding an effect: its struct in cdpm/model/case.hpp (a member of CableEffects or Effects),
/// one entry in src/model/effect_registry.cpp, and its physics. A parameter correction of the
/// comparison (EA, mass, ...) is one entry of the corrections table in the same file.

#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "cdpm/model/case.hpp"

namespace cdpm {

/// Which parts of cdpm model an effect (bit set).
enum Subsystem : unsigned { kStatics = 1u, kDynamics = 2u, kSensors = 4u };

/// Where an effect may be given in a case file.
enum class EffectScope {
  kCase,            ///< `effects` only
  kCaseOrCableType  ///< `effects` (every cable) or `cable_types.NAME.effects` (that type's cables)
};

/// How a parameter is written in the case file.
enum class ParamKind {
  kNumber,     ///< a number
  kVector3,    ///< a list of 3 numbers
  kBool,       ///< true or false
  kDirection,  ///< a list of 3 numbers, normalised when read (optional field)
  kCableMap,   ///< the effect's body is a map L1..Ln -> number (one value per cable)
  kColumnMap   ///< the effect's body is a map measured column -> number
};

/// The values a parameter accepts (Validate).
enum class ParamRange {
  kFinite,       ///< any finite number (every component)
  kNonNegative,  ///< >= 0 (every component)
  kFraction,     ///< in [0, 1]
  kUnitVector    ///< a direction (normalised by the reader)
};

struct EffectParam {
  std::string key;  ///< e.g. "coefficient"; for the map kinds the doc name of the keys ("Lj")
  ParamKind kind = ParamKind::kNumber;
  std::string unit;  ///< SI unit, "-" when dimensionless, "" for a bool
  ParamRange range = ParamRange::kFinite;
  bool required = false;
  bool per_type = true;    ///< may be given under cable_types.NAME.effects (false: a body property)
  std::string components;  ///< vectors: how the reader names them, e.g. "[vx, vy, vz]"
  std::string doc;
};

/// Pointers to one effect's fields inside an Effects or CableEffects object.
using EffectField =
    std::variant<double*, Eigen::Vector3d*, bool*, std::optional<Eigen::Vector3d>*,
                 std::vector<std::pair<int, double>>*, std::vector<std::pair<std::string, double>>*>;
struct EffectFields {
  bool* listed = nullptr;           ///< null for the map kinds: listed = not empty
  std::vector<EffectField> params;  ///< in the order of EffectSpec::params
};

/// What a comparison knows when it asks an effect for its candidates.
struct FitContext {
  bool dynamic = false;   ///< false: a static table (poses), true: a time series
  double span = 0.0;      ///< m, largest distance anchor - end-effector position
  double weight = 0.0;    ///< N, m |g|
  double arm = 0.0;       ///< m, largest |attachment|
  double ea_min = 0.0;    ///< N, smallest EA of the cables
  double duration = 0.0;  ///< s, length of the record (dynamic)
  /// Measured columns and the range (max - min, or a floor) of their values (dynamic).
  std::vector<std::pair<std::string, double>> channels;
};

/// One fittable parameter: a cdpm_compare candidate. Values are absolute.
struct EffectFit {
  std::string parameter;  ///< the effect's parameter, a vector component (force_x), Lj, a column
  double lo = 0.0, hi = 0.0;
  double base = 0.0;         ///< the case's own value
  bool discrete = false;     ///< a boolean: base (off) and hi (on) only
  bool output_only = false;  ///< changes what the sensors report, not the physics
};

/// Where EffectSpec::check reports a problem (Validate supplies the file and the line).
class EffectProblems {
 public:
  virtual ~EffectProblems() = default;
  [[noreturn]] virtual void Fail(const std::string& key, const std::string& expected,
                                 const std::string& found) const = 0;
};

struct EffectSpec {
  std::string key;
  EffectScope scope = EffectScope::kCase;
  unsigned subsystems = 0;  ///< Subsystem bits
  std::vector<EffectParam> params;
  std::string physics;  ///< one line for the docs table
  /// Non-empty: the effect changes a static equilibrium even though the statics does not model
  /// it; cdpm_static says so, with this text (what the statics does instead).
  std::string statics_instead;
  /// The parameters that must all be nonzero for the effect to act at rest (statics_instead).
  std::vector<std::string> acts_at_rest;
  /// Fields of the effect: in CableEffects (cable-scope effects) or in Effects (the others).
  EffectFields (*cable_fields)(CableEffects&) = nullptr;
  EffectFields (*case_fields)(Effects&) = nullptr;
  /// Which comparisons fit it: kStatics (static tables), kDynamics (time series); 0 = none.
  unsigned compared = 0;
  /// Its candidates for a case in a comparison named by `compared` (may be empty, e.g. when the
  /// case cannot show the effect).
  std::vector<EffectFit> (*fit)(const Case&, const FitContext&) = nullptr;
  /// Called after a candidate set a case-wide value (e.g. a default that makes it act).
  void (*on_set)(Effects&) = nullptr;
  /// A structural effect: it changes the mechanics (stiffness, load, geometry, damping of the
  /// cables) enough that a large value is plausible and the chi^2 is far from quadratic over its
  /// range. cdpm_compare refits its candidates globally (a coarse grid over the range, then
  /// Gauss-Newton: DiagnosisOptions::global_grid), whatever their local score (Candidate::global).
  bool structural = false;
  /// The quasi_static scheme models the effect's action on the body whole (no cable nodes: not
  /// their vibration, drag or string damping). cdpm_compare screens its candidates on that scheme,
  /// ~15x cheaper per run, and fits the non-structural leaders there, when a check on the record
  /// finds the two models' signatures alike; only the best are refitted with the case's own
  /// (DiagnosisOptions::surrogate, Candidate::surrogate).
  bool quasi_static = false;
  /// Acts on the cable nodes only (a cable effect): the quasi_static scheme, which has none, does
  /// not model it (CableSystem refuses such a case with it active), and RemoveCableNodeEffects
  /// removes it from a case that is to run on that scheme.
  bool cable_nodes_only = false;
  /// Checks beyond the parameters' ranges (e.g. a cable type needs a diameter).
  void (*check)(const Case&, const EffectProblems&) = nullptr;
};

/// Every effect, in a fixed order (the order of the candidates and of the docs table).
const std::vector<EffectSpec>& EffectRegistry();
/// The effect with this key, or nullptr.
const EffectSpec* FindEffect(const std::string& key);

/// The fields of `spec` in the case-wide effects / in a cable type's effects (cable scope only).
EffectFields FieldsOf(const EffectSpec& spec, Effects& all);
EffectFields FieldsOf(const EffectSpec& spec, CableEffects& type);
/// Whether the effect is listed (for the map kinds: has an entry).
bool IsListed(const EffectFields& f);
/// Listed, and some number, vector component, bool or map entry is nonzero (directions aside).
bool IsActive(const EffectFields& f);
/// Listed in both with the same values, or listed in neither.
bool SameEffect(const EffectFields& a, const EffectFields& b);
/// Every effect, case-wide and per cable type (types matched by position), as SameEffect.
bool SameEffects(const Case& a, const Case& b);

/// The case-wide value of a fit parameter (see EffectFit::parameter); 0 when not listed.
/// @throws cdpm::Error for a parameter the effect does not have.
double EffectValue(const Case& c, const EffectSpec& spec, const std::string& parameter);
/// Sets a fit parameter case-wide: lists the effect, sets the value, and clears the per-type
/// overrides of a cable effect (so that the value acts on every cable). @throws cdpm::Error as above.
void SetEffectValue(Case& c, const EffectSpec& spec, const std::string& parameter, double x);

// ---------------------------------------------------------------- parameter corrections

/// A correction of a case parameter that the comparisons fit (zero = the case as given).
struct CorrectionSpec {
  std::string name;  ///< e.g. "EA"
  std::string doc;
  std::vector<EffectFit> (*fit)(const Case&, const FitContext&) = nullptr;
  /// Sets the correction `parameter` to x on k, relative to the case as given (`base`).
  void (*apply)(Case& k, const Case& base, const std::string& parameter, double x) = nullptr;
  /// Refitted globally whatever its local score, as EffectSpec::structural.
  bool structural = false;
  /// As EffectSpec::quasi_static (every correction is a parameter of the body or the cables that
  /// the quasi_static scheme has).
  bool quasi_static = true;
};
const std::vector<CorrectionSpec>& CorrectionRegistry();
const CorrectionSpec* FindCorrection(const std::string& name);

/// Applies a candidate change (an effect's fit parameter or a correction) to `k`, relative to
/// `base` (the case as given). @throws cdpm::Error naming an unknown name or parameter.
void ApplyChange(Case& k, const Case& base, const std::string& name, const std::string& parameter, double x);

// ---------------------------------------------------------------- outputs from the table

/// One line per effect that a case lists, acts at rest, and the statics does not model, e.g.
/// "effects.pulley is not modelled by the statics; cable c1: leaves its anchor as a fixed point
/// (only cdpm_dyn models it)".
std::vector<std::string> StaticsIgnoredEffects(const Case& c);

/// Unlists every EffectSpec::cable_nodes_only effect, case-wide and per cable type: the case as
/// the quasi_static scheme can run it (cdpm_compare's quasi-static screening model).
void RemoveCableNodeEffects(Case& c);

/// docs/effects.md, generated from the table (a test keeps the file in step).
std::string EffectsMarkdown();

}  // namespace cdpm
