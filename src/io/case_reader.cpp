#include "cdpm/io/case_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/parser.h>
#include <yaml-cpp/yaml.h>

#include "../model/case_validation.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/core/limits.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/io/csv.hpp"
#include "cdpm/model/effect_registry.hpp"
#include "text_file.hpp"

namespace cdpm {
namespace {

constexpr const char* kFormat = "cdpm-case/1";

/// A YAML value and where it is: its key path ("cables[1].anchor") and the 1-based line of
/// its key (of the item, in a list).
struct Field {
  YAML::Node node;
  std::string path;
  int line = 0;
};

/// The entries of a YAML map in file order, keys already checked.
struct Entries {
  Field self;
  std::vector<std::pair<std::string, Field>> items;

  const Field* Find(std::string_view key) const {
    for (const auto& [name, field] : items) {
      if (name == key) return &field;
    }
    return nullptr;
  }
};

using Keys = std::vector<std::string_view>;

std::string Join(const Keys& keys) {
  std::string s;
  for (std::size_t k = 0; k < keys.size(); ++k) s += (k > 0 ? ", " : "") + std::string(keys[k]);
  return s;
}

std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Scalar:
      // A quoted scalar is a string in YAML even when it looks like a number.
      return node.Tag() == "!" ? "the string \"" + node.Scalar() + "\"" : "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(node.size());
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

bool IsPlainScalar(const YAML::Node& node) { return node.IsScalar() && node.Tag() != "!"; }

int LineOfNode(const YAML::Node& node, int fallback) {
  const int line = node.Mark().line;
  return line >= 0 ? line + 1 : fallback;
}

/// Keys of the effects that may be given at a place: case-wide (every effect) or per cable type.
Keys EffectKeys(bool per_type) {
  Keys keys;
  for (const EffectSpec& spec : EffectRegistry()) {
    if (!per_type || spec.scope == EffectScope::kCaseOrCableType) keys.push_back(spec.key);
  }
  return keys;
}

const char* ToString(WorkspaceRegion::Type t) {
  switch (t) {
    case WorkspaceRegion::Type::kBox:
      return "box";
    case WorkspaceRegion::Type::kSphere:
      return "sphere";
    case WorkspaceRegion::Type::kCrown:
      return "crown";
    case WorkspaceRegion::Type::kCylinder:
      return "cylinder";
  }
  return "unknown";
}

std::optional<WorkspaceRegion::Type> RegionTypeFromString(const std::string& s) {
  for (const auto t : {WorkspaceRegion::Type::kBox, WorkspaceRegion::Type::kSphere,
                       WorkspaceRegion::Type::kCrown, WorkspaceRegion::Type::kCylinder}) {
    if (s == ToString(t)) return t;
  }
  return std::nullopt;
}

/// The documents of a YAML stream, counted without YAML::LoadAll: yaml-cpp 0.7's LoadAll never
/// returns on a stream where a document starts with a token no node can start with (",",
/// "- 1\n,"): the parser then yields an empty document at the same place again and again
/// (jbeder/yaml-cpp#1040, fixed upstream by PR #1319 after 0.7). Found by fuzzing.
struct DocumentScan {
  int documents = 0;
  int second_document_line = 0;  ///< 1-based
  int stuck_line = 0;            ///< > 0: the parser made no progress at this line
};

class DocumentCounter : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark& mark) override {
    ++documents;
    if (documents == 2) second_line = mark.line + 1;
    depth_ = 0;
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override {
    if (depth_ > 0) return;
    root_null = true;
    null_pos = mark.pos;
    null_line = mark.line + 1;
  }
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    ++depth_;
  }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    ++depth_;
  }
  void OnMapEnd() override { --depth_; }

  int documents = 0, second_line = 0;
  bool root_null = false;
  int null_pos = -1, null_line = 0;

 private:
  int depth_ = 0;
};

DocumentScan ScanDocuments(const std::string& text) {
  std::istringstream in(text);
  YAML::Parser parser(in);
  DocumentCounter counter;
  DocumentScan scan;
  int last_null_pos = -2;
  while (true) {
    counter.root_null = false;
    if (!parser.HandleNextDocument(counter)) break;
    if (counter.root_null) {
      // An empty document where the previous one was: no progress, it would go on for ever.
      if (counter.null_pos == last_null_pos) {
        scan.stuck_line = counter.null_line;
        break;
      }
      last_null_pos = counter.null_pos;
    }
  }
  scan.documents = counter.documents;
  scan.second_document_line = counter.second_line;
  return scan;
}

/// Reads one case. Keeps the line of every key it visits so that the errors Validate raises
/// after parsing can point at the offending line too.
class Parser {
 public:
  Parser(std::string file, std::string base_dir) : file_(std::move(file)), base_dir_(std::move(base_dir)) {}

  Case Parse(const std::string& text) {
    if (text.size() > limits::kMaxCaseFileBytes) {
      throw Error(file_, 0, "", "a case file of at most " + internal::FormatBytes(limits::kMaxCaseFileBytes),
                  internal::FormatBytes(text.size()));
    }
    internal::RejectNulBytes(text, file_, "a YAML case file");
    YAML::Node root;
    int documents = 0;
    int second_document_line = 0;
    try {
      const DocumentScan scan = ScanDocuments(text);
      if (scan.stuck_line > 0) {
        throw Error(file_, scan.stuck_line, "", "valid YAML",
                    "a token that starts no YAML node (a stray ',' or the like)");
      }
      documents = scan.documents;
      second_document_line = scan.second_document_line;
      if (documents > 0) root = YAML::Load(text);
    } catch (const YAML::DeepRecursion& e) {
      // yaml-cpp's own word for it is "bad file".
      throw Error(file_, e.mark.line >= 0 ? e.mark.line + 1 : 0, "",
                  "YAML nested less than " + std::to_string(e.depth()) + " levels deep",
                  "nesting " + std::to_string(e.depth()) + " levels deep");
    } catch (const YAML::Exception& e) {
      throw Error(file_, e.mark.line >= 0 ? e.mark.line + 1 : 0, "", "valid YAML", e.msg);
    }
    if (documents > 1) {
      throw Error(file_, second_document_line, "", "one YAML document (one case per file)",
                  std::to_string(documents) + " documents");
    }
    const Field top_field{root, "", 1};
    const char* kCase = "a case: a YAML map starting with format: cdpm-case/1";
    if (documents == 0) Fail(top_field, kCase, "an empty file");
    if (!root.IsMap()) Fail(top_field, kCase);
    const Entries top = ReadMap(
        top_field, {"format", "name", "source", "gravity", "end_effector", "cable_types", "cables",
                    "discretization", "effects", "drive", "initial_state", "simulation", "workspace"});
    Case c;
    c.path = file_;
    const Field& format = Require(top, "format", std::string("'") + kFormat + "'");
    c.format = ReadString(format);
    if (c.format != kFormat) Fail(format, std::string("'") + kFormat + "'");
    if (const Field* f = top.Find("name")) c.name = ReadString(*f);
    if (const Field* f = top.Find("source")) c.source = ReadString(*f);
    if (const Field* f = top.Find("gravity")) c.gravity = ReadVector3(*f);

    ReadEndEffector(Require(top, "end_effector", "a map"), c.end_effector);
    if (const Field* f = top.Find("discretization")) ReadDiscretization(*f, c.discretization);
    ReadCableTypes(Require(top, "cable_types", "a map of cable types"), c);
    ReadCables(Require(top, "cables", "a list of cables"), c);
    if (const Field* f = top.Find("effects")) ReadEffects(*f, c.effects);
    if (const Field* f = top.Find("drive")) ReadDrive(*f, c);
    if (const Field* f = top.Find("initial_state")) ReadInitialState(*f, c.initial_state);
    if (const Field* f = top.Find("simulation")) ReadSimulation(*f, c.simulation);
    if (const Field* f = top.Find("workspace")) ReadWorkspace(*f, c);

    internal::ValidateCase(c, [this](const std::string& key) { return LineOfKey(key); });
    return c;
  }

 private:
  // ---------------------------------------------------------------- diagnostics

  [[noreturn]] void Fail(const Field& f, const std::string& expected) const {
    Fail(f, expected, Describe(f.node));
  }
  [[noreturn]] void Fail(const Field& f, const std::string& expected, const std::string& found) const {
    throw Error(file_, f.line, f.path, expected, found);
  }

  /// Line of a key path, or of its nearest parent that was read ("cables[2].nodes" filled
  /// from discretization has the line of "cables[2]").
  int LineOfKey(std::string key) const {
    while (!key.empty()) {
      if (const auto it = lines_.find(key); it != lines_.end()) return it->second;
      const std::size_t cut = key.find_last_of(".[");
      if (cut == std::string::npos) break;
      key.resize(cut);
    }
    return 0;
  }

  // ---------------------------------------------------------------- structure

  static std::string ChildPath(const std::string& parent, std::string_view key) {
    return parent.empty() ? std::string(key) : parent + "." + std::string(key);
  }

  /// The map at f with its keys checked against `allowed` (any key when `any_key`).
  Entries ReadMap(const Field& f, const Keys& allowed, bool any_key = false) {
    if (!f.node.IsMap()) Fail(f, "a map" + (any_key ? "" : " of " + Join(allowed)));
    Entries entries{f, {}};
    for (auto it = f.node.begin(); it != f.node.end(); ++it) {
      if (!it->first.IsScalar()) Fail(f, "plain keys", "a key that is " + Describe(it->first));
      const std::string key = it->first.Scalar();
      Field child{it->second, ChildPath(f.path, key), LineOfNode(it->first, f.line)};
      if (!any_key && std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        Fail(child, "one of " + Join(allowed), "the unknown key '" + key + "'");
      }
      if (entries.Find(key) != nullptr) Fail(child, "each key once", "'" + key + "' again");
      lines_.emplace(child.path, child.line);
      entries.items.emplace_back(key, std::move(child));
    }
    return entries;
  }

  /// The items of the list at f, with paths "path[k]".
  std::vector<Field> ReadList(const Field& f, const std::string& expected) {
    if (!f.node.IsSequence()) Fail(f, expected);
    std::vector<Field> items;
    for (std::size_t k = 0; k < f.node.size(); ++k) {
      const YAML::Node item = f.node[k];
      Field child{item, f.path + "[" + std::to_string(k) + "]", LineOfNode(item, f.line)};
      lines_.emplace(child.path, child.line);
      items.push_back(std::move(child));
    }
    return items;
  }

  const Field& Require(const Entries& m, std::string_view key, const std::string& expected) const {
    if (const Field* f = m.Find(key)) return *f;
    Fail(Field{YAML::Node(), ChildPath(m.self.path, key), m.self.line}, expected + " (required)",
         "no such key");
  }

  // ---------------------------------------------------------------- scalars and vectors

  double ReadNumber(const Field& f) const {
    if (!IsPlainScalar(f.node)) Fail(f, "a number");
    std::string_view s = f.node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars rejects '+'
    double value = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    const bool whole = end == s.data() + s.size();
    if (ec == std::errc::result_out_of_range && whole) Fail(f, "a finite number");
    if (ec != std::errc() || !whole) {
      // YAML's own spellings of infinity and NaN are numbers, but not finite ones.
      std::string lower(s);
      for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (lower == ".inf" || lower == "-.inf" || lower == ".nan") Fail(f, "a finite number");
      Fail(f, "a number");
    }
    if (!std::isfinite(value)) Fail(f, "a finite number");
    return value;
  }

  long long ReadInteger(const Field& f) const {
    if (!IsPlainScalar(f.node)) Fail(f, "an integer");
    std::string_view s = f.node.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    long long value = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (ec != std::errc() || end != s.data() + s.size()) Fail(f, "an integer");
    return value;
  }

  int ReadInt(const Field& f) const {
    const long long value = ReadInteger(f);
    if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
      Fail(f, "an integer in the range of int");
    }
    return static_cast<int>(value);
  }

  bool ReadBool(const Field& f) const {
    if (IsPlainScalar(f.node)) {
      const std::string& s = f.node.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    Fail(f, "true or false");
  }

  std::string ReadString(const Field& f) const {
    if (!f.node.IsScalar()) Fail(f, "a string");
    return f.node.Scalar();
  }

  template <class Enum>
  Enum ReadEnum(const Field& f, std::optional<Enum> (*parse)(const std::string&), const char* choices) const {
    if (f.node.IsScalar()) {
      if (const std::optional<Enum> value = parse(f.node.Scalar())) return *value;
    }
    Fail(f, std::string("one of ") + choices);
  }

  /// A list of exactly n numbers; `what` says what they are, for the message.
  Eigen::VectorXd ReadNumbers(const Field& f, int n, const std::string& what = "") {
    const std::string expected =
        "a list of " + std::to_string(n) + " numbers" + (what.empty() ? "" : " " + what);
    if (!f.node.IsSequence()) Fail(f, expected);
    if (f.node.size() != static_cast<std::size_t>(n)) Fail(f, expected);
    Eigen::VectorXd v(n);
    const std::vector<Field> items = ReadList(f, expected);
    for (int k = 0; k < n; ++k) v(k) = ReadNumber(items[static_cast<std::size_t>(k)]);
    return v;
  }

  Eigen::Vector3d ReadVector3(const Field& f, const std::string& what = "") {
    return ReadNumbers(f, 3, what);
  }

  /// A direction, normalised; it must not be zero.
  Eigen::Vector3d ReadDirection(const Field& f) {
    const Eigen::Vector3d v = ReadVector3(f, "[x, y, z]");
    if (!(v.norm() > 0.0)) Fail(f, "a nonzero direction [x, y, z]", "a zero vector");
    return v.normalized();
  }

  /// 6 values [x y z alpha beta gamma] for a rigid body, 3 values [x y z] for a point mass
  /// (the angles are then zero). `what` names the quantity for the message.
  Vector6d ReadPoseLike(const Field& f, const char* rigid_what, const char* point_what) {
    Vector6d q = Vector6d::Zero();
    if (point_mass_) {
      q.head<3>() = ReadNumbers(f, 3, std::string(point_what) + " (point_mass)");
    } else {
      q = ReadNumbers(f, 6, rigid_what);
    }
    return q;
  }
  Vector6d ReadPose(const Field& f) { return ReadPoseLike(f, "[x, y, z, alpha, beta, gamma]", "[x, y, z]"); }
  Vector6d ReadTwist(const Field& f) { return ReadPoseLike(f, "[vx, vy, vz, wx, wy, wz]", "[vx, vy, vz]"); }

  // ---------------------------------------------------------------- sections

  void ReadEndEffector(const Field& f, EndEffector& ee) {
    const Entries m = ReadMap(f, {"type", "mass", "inertia", "com", "pose"});
    ee.type = ReadEnum(Require(m, "type", "rigid_body or point_mass"), EndEffectorTypeFromString,
                       "rigid_body, point_mass");
    point_mass_ = ee.type == EndEffectorType::kPointMass;
    ee.mass = ReadNumber(Require(m, "mass", "a number (kg)"));
    const Field& pose =
        Require(m, "pose", point_mass_ ? "a list of 3 numbers [x, y, z]" : "a list of 6 numbers");
    ee.pose = ReadPose(pose);
    const char* kInertia = "a list of 3 numbers [Ixx, Iyy, Izz] or 6 [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]";
    if (point_mass_) {
      if (const Field* inertia = m.Find("inertia")) {
        Fail(*inertia, "no inertia for a point_mass (remove the key)");
      }
      if (const Field* com = m.Find("com")) {
        Fail(*com, "no com for a point_mass (its mass sits at its position; remove the key)");
      }
      ee.inertia_B.setZero();
      ee.com_B.setZero();
      return;
    }
    if (const Field* com = m.Find("com")) ee.com_B = ReadVector3(*com, "[x, y, z] (m, body frame)");
    const Field& inertia = Require(m, "inertia", kInertia);
    if (!inertia.node.IsSequence() || (inertia.node.size() != 3 && inertia.node.size() != 6)) {
      Fail(inertia, kInertia);
    }
    const int n = static_cast<int>(inertia.node.size());
    const Eigen::VectorXd v = ReadNumbers(inertia, n);
    Eigen::Matrix3d I = v.head<3>().asDiagonal();
    if (n == 6) {
      I(0, 1) = I(1, 0) = v(3);
      I(0, 2) = I(2, 0) = v(4);
      I(1, 2) = I(2, 1) = v(5);
    }
    ee.inertia_B = I;
  }

  void ReadDiscretization(const Field& f, Discretization& d) {
    const Entries m = ReadMap(f, {"nodes", "scheme", "quasi_static_cable_mass"});
    if (const Field* nodes = m.Find("nodes")) d.nodes = ReadInt(*nodes);
    if (const Field* scheme = m.Find("scheme")) {
      d.scheme = ReadEnum(*scheme, SchemeFromString, "du2012, lumped, quasi_static");
    }
    if (const Field* mass = m.Find("quasi_static_cable_mass")) {
      d.quasi_static_cable_mass = ReadEnum(*mass, QuasiStaticCableMassFromString, "none, lumped");
    }
  }

  void ReadCableTypes(const Field& f, Case& c) {
    const Entries types = ReadMap(f, {}, /*any_key=*/true);
    if (types.items.empty()) Fail(f, "at least one cable type", "an empty map");
    for (const auto& [name, field] : types.items) {
      const Entries m = ReadMap(field, {"EA", "rho", "diameter", "breaking_load", "effects"});
      CableType t;
      t.name = name;
      t.EA = ReadNumber(Require(m, "EA", "a number (N)"));
      t.rho = ReadNumber(Require(m, "rho", "a number (kg/m)"));
      if (const Field* d = m.Find("diameter")) t.diameter = ReadNumber(*d);
      if (const Field* b = m.Find("breaking_load")) t.breaking_load = ReadNumber(*b);
      if (const Field* e = m.Find("effects")) ReadCableTypeEffects(*e, t.effects);
      c.cable_types.push_back(std::move(t));
    }
  }

  void ReadCables(const Field& f, Case& c) {
    const std::vector<Field> items = ReadList(f, "a list of cables");
    if (items.empty()) Fail(f, "a list of at least one cable", "an empty list");
    Keys type_names;
    for (const CableType& t : c.cable_types) type_names.push_back(t.name);
    for (std::size_t j = 0; j < items.size(); ++j) {
      const Entries m =
          ReadMap(items[j], {"name", "type", "anchor", "attachment", "length", "nodes", "pulley"});
      Cable cable;
      cable.name = "c" + std::to_string(j + 1);
      if (const Field* name = m.Find("name")) cable.name = ReadString(*name);
      const Field& type = Require(m, "type", "the name of a cable type");
      const std::string type_name = ReadString(type);
      const auto it = std::find(type_names.begin(), type_names.end(), type_name);
      if (it == type_names.end()) Fail(type, "one of the cable_types " + Join(type_names));
      cable.type = static_cast<int>(it - type_names.begin());
      cable.anchor_W = ReadVector3(Require(m, "anchor", "a list of 3 numbers [x, y, z]"));
      if (point_mass_) {
        // The cable ends at the mass; [0, 0, 0] is tolerated, Validate rejects anything else.
        if (const Field* a = m.Find("attachment")) cable.attachment_B = ReadVector3(*a);
      } else {
        cable.attachment_B =
            ReadVector3(Require(m, "attachment", "a list of 3 numbers [x, y, z] (body frame)"));
      }
      if (const Field* length = m.Find("length")) cable.length = ReadNumber(*length);
      cable.nodes = c.discretization.nodes;
      if (const Field* nodes = m.Find("nodes")) cable.nodes = ReadInt(*nodes);
      if (const Field* pulley = m.Find("pulley")) {
        // The pulley effect's own keys (radius, axis), for this cable only.
        PulleyEffect& p = cable.pulley;
        ReadEffect(*FindEffect("pulley"), *pulley, EffectFields{&p.listed, {&p.radius, &p.axis}},
                   /*per_type=*/true);
      }
      c.cables.push_back(std::move(cable));
    }
  }

  /// cable_types.NAME.effects: the cable effects of the registry, each replacing the case-wide one.
  void ReadCableTypeEffects(const Field& f, CableEffects& e) {
    const Keys allowed = EffectKeys(/*per_type=*/true);
    for (const auto& [name, value] : ReadMap(f, {}, /*any_key=*/true).items) {
      const EffectSpec* spec = FindEffect(name);
      if (spec == nullptr || spec->scope != EffectScope::kCaseOrCableType) {
        Fail(value, "one of " + Join(allowed),
             spec ? "'" + name + "', which is not a cable property (give it under effects)"
                  : "the unknown key '" + name + "'");
      }
      ReadEffect(*spec, value, FieldsOf(*spec, e), /*per_type=*/true);
    }
  }

  void ReadEffects(const Field& f, Effects& e) {
    for (const auto& [name, value] : ReadMap(f, EffectKeys(/*per_type=*/false)).items) {
      const EffectSpec& spec = *FindEffect(name);
      ReadEffect(spec, value, FieldsOf(spec, e), /*per_type=*/false);
    }
  }

  /// One effect's map into its fields (the registry's entry says which keys, kinds and units).
  void ReadEffect(const EffectSpec& spec, const Field& f, const EffectFields& fields, bool per_type) {
    const EffectParam& first = spec.params.front();
    if (first.kind == ParamKind::kCableMap || first.kind == ParamKind::kColumnMap) {
      // The body is a map of cables (L1..Ln) or measured columns to numbers; Validate checks the
      // names, which needs the number of cables.
      for (const auto& [key, value] : ReadMap(f, {}, /*any_key=*/true).items) {
        if (auto* m = std::get_if<std::vector<std::pair<int, double>>*>(&fields.params.front())) {
          (*m)->emplace_back(CableIndexOfColumn(key, value), ReadNumber(value));
        } else {
          std::get<std::vector<std::pair<std::string, double>>*>(fields.params.front())
              ->emplace_back(key, ReadNumber(value));
        }
      }
      return;
    }
    Keys keys;
    for (const EffectParam& p : spec.params) {
      if (!per_type || p.per_type) keys.push_back(p.key);
    }
    const Entries m = ReadMap(f, keys);
    if (fields.listed) *fields.listed = true;
    for (std::size_t i = 0; i < spec.params.size(); ++i) {
      const EffectParam& p = spec.params[i];
      if (per_type && !p.per_type) continue;
      const std::string expected = p.kind == ParamKind::kBool         ? std::string("true or false")
                                   : p.range == ParamRange::kFraction ? std::string("a number in [0, 1]")
                                                                      : "a number (" + p.unit + ")";
      const Field* value = p.required ? &Require(m, p.key, expected) : m.Find(p.key);
      if (value == nullptr) continue;
      const EffectField& field = fields.params[i];
      switch (p.kind) {
        case ParamKind::kNumber:
          *std::get<double*>(field) = ReadNumber(*value);
          break;
        case ParamKind::kBool:
          *std::get<bool*>(field) = ReadBool(*value);
          break;
        case ParamKind::kVector3:
          *std::get<Eigen::Vector3d*>(field) = ReadVector3(*value, p.components + " (" + p.unit + ")");
          break;
        case ParamKind::kDirection:
          *std::get<std::optional<Eigen::Vector3d>*>(field) = ReadDirection(*value);
          break;
        case ParamKind::kCableMap:
        case ParamKind::kColumnMap:
          CDPM_DEMAND(false, "a map parameter besides others: " + spec.key);
          break;
      }
    }
  }

  /// 0-based cable index of a key "Lj" (j >= 1); the range is checked by Validate.
  int CableIndexOfColumn(const std::string& key, const Field& f) const {
    int j = 0;
    const char* begin = key.data() + 1;
    const char* end = key.data() + key.size();
    if (key.size() < 2 || key[0] != 'L' || key[1] == '0' || std::from_chars(begin, end, j).ptr != end ||
        j < 1) {
      Fail(f, "a cable length column L1..Ln", "the key '" + key + "'");
    }
    return j - 1;
  }

  void ReadDrive(const Field& f, Case& c) {
    const Entries m = ReadMap(f, {"lengths", "pose_path", "sine"});
    if (m.items.size() != 1) {
      Fail(f, "exactly one of lengths, pose_path, sine",
           m.items.empty() ? "none" : std::to_string(m.items.size()) + " of them");
    }
    const auto& [kind, value] = m.items.front();
    Drive& d = c.drive;
    if (kind == "lengths") {
      d.kind = Drive::Kind::kLengths;
      std::filesystem::path table_path(ReadString(value));
      if (table_path.is_relative()) table_path = std::filesystem::path(base_dir_) / table_path;
      try {
        d.lengths = ReadLengthTable(table_path.lexically_normal().string(), c.num_cables());
      } catch (const Error& e) {
        Fail(value,
             "a cable length table t,L1..L" + std::to_string(c.num_cables()) + " (formats.md section 3)",
             e.what());
      }
    } else if (kind == "pose_path") {
      d.kind = Drive::Kind::kPosePath;
      const Entries path = ReadMap(value, {"waypoints", "statics"});
      const char* kWaypoint = "a waypoint [t, pose]";
      for (const Field& item :
           ReadList(Require(path, "waypoints", "a list of [t, pose]"), "a list of [t, pose]")) {
        if (!item.node.IsSequence() || item.node.size() != 2) Fail(item, kWaypoint);
        const std::vector<Field> parts = ReadList(item, kWaypoint);
        d.pose_path.waypoints.emplace_back(ReadNumber(parts[0]), ReadPose(parts[1]));
      }
      if (const Field* statics = path.Find("statics")) {
        d.pose_path.statics = ReadEnum(*statics, CableModelFromString, "straight, parabolic, catenary");
      }
    } else {
      d.kind = Drive::Kind::kSine;
      Keys cable_names;
      for (const Cable& cable : c.cables) cable_names.push_back(cable.name);
      for (const Field& item : ReadList(value, "a list of {cable, amplitude, frequency, phase}")) {
        const Entries term = ReadMap(item, {"cable", "amplitude", "frequency", "phase"});
        SineDrive s;
        const Field& cable = Require(term, "cable", "a cable name");
        s.cable = c.FindCable(ReadString(cable));
        if (s.cable < 0) Fail(cable, "one of the cables " + Join(cable_names));
        s.amplitude = ReadNumber(Require(term, "amplitude", "a number (m)"));
        s.frequency = ReadNumber(Require(term, "frequency", "a number (Hz)"));
        if (const Field* phase = term.Find("phase")) s.phase = ReadNumber(*phase);
        d.sine.push_back(s);
      }
    }
  }

  void ReadInitialState(const Field& f, InitialState& s) {
    const Entries m = ReadMap(f, {"equilibrium", "pose", "pose_offset", "velocity"});
    if (const Field* eq = m.Find("equilibrium")) s.equilibrium = ReadBool(*eq);
    if (const Field* pose = m.Find("pose")) {
      if (m.Find("pose_offset")) {
        Fail(*pose, "either pose (absolute) or pose_offset (from the equilibrium), not both",
             "both initial_state.pose and initial_state.pose_offset");
      }
      s.pose = ReadPose(*pose);
    }
    if (const Field* offset = m.Find("pose_offset")) s.pose_offset = ReadPose(*offset);
    if (const Field* velocity = m.Find("velocity")) s.velocity = ReadTwist(*velocity);
  }

  void ReadSimulation(const Field& f, Simulation& s) {
    const Entries m = ReadMap(f, {"t_end", "output_dt", "integrator", "rtol", "atol"});
    s.listed = true;
    s.t_end = ReadNumber(Require(m, "t_end", "a number (s)"));
    if (const Field* dt = m.Find("output_dt")) s.output_dt = ReadNumber(*dt);
    if (const Field* integrator = m.Find("integrator")) {
      // "auto" or a name from the library's list of methods, checked here for the key's line.
      s.integrator = ReadString(*integrator);
      if (s.integrator != "auto" && !IntegratorKindFromString(s.integrator)) {
        Fail(*integrator, "one of auto, " + IntegratorNames(), "'" + s.integrator + "'");
      }
    }
    if (const Field* rtol = m.Find("rtol")) s.rtol = ReadNumber(*rtol);
    if (const Field* atol = m.Find("atol")) s.atol = ReadNumber(*atol);
  }

  void ReadRegion(const Field& f, WorkspaceRegion& r) {
    const Entries m = ReadMap(f, {"type", "center", "radius", "z_range", "size", "surface"});
    r.type =
        ReadEnum(Require(m, "type", "a region type"), RegionTypeFromString, "box, sphere, crown, cylinder");
    using Type = WorkspaceRegion::Type;
    Keys uses;  // keys of this region type besides `type`; all but `surface` are required
    switch (r.type) {
      case Type::kBox:
        uses = {"center", "size"};
        break;
      case Type::kSphere:
        uses = {"center", "radius", "surface"};
        break;
      case Type::kCrown:
        uses = {"center", "radius", "z_range", "surface"};
        break;
      case Type::kCylinder:
        uses = {"center", "radius", "z_range"};
        break;
    }
    for (const auto& [key, value] : m.items) {
      if (key != "type" && std::find(uses.begin(), uses.end(), key) == uses.end()) {
        Fail(value, std::string("only ") + Join(uses) + " for a " + ToString(r.type) + " region",
             "the key '" + key + "'");
      }
    }
    for (const std::string_view key : uses) {
      if (key != "surface") Require(m, key, "a value for a " + std::string(ToString(r.type)));
    }
    r.center = ReadVector3(Require(m, "center", "a list of 3 numbers"), "[x, y, z] (m)");
    if (const Field* radius = m.Find("radius")) r.radius = ReadNumber(*radius);
    if (const Field* z = m.Find("z_range")) r.z_range = ReadNumbers(*z, 2, "[z_min, z_max] (m)");
    if (const Field* size = m.Find("size")) r.size = ReadVector3(*size, "edge lengths (m)");
    if (const Field* surface = m.Find("surface")) r.surface = ReadBool(*surface);
  }

  void ReadOrientation(const Field& f, const Vector6d& pose, Workspace& w) {
    const char* kExpected = "'fixed' or a map of ranges {alpha: [min, max], beta: ..., gamma: ...}";
    if (f.node.IsScalar()) {
      if (f.node.Scalar() != "fixed") Fail(f, kExpected);
      w.orientation_fixed = true;
      return;
    }
    if (!f.node.IsMap()) Fail(f, kExpected);
    const Keys angles = {"alpha", "beta", "gamma"};
    const Entries m = ReadMap(f, angles);
    w.orientation_fixed = false;
    for (int k = 0; k < 3; ++k) {
      if (const Field* range = m.Find(angles[static_cast<std::size_t>(k)])) {
        w.angle_ranges.col(k) = ReadNumbers(*range, 2, "[min, max] (rad)");
      } else {
        w.angle_ranges.col(k).setConstant(pose(3 + k));
      }
    }
  }

  void ReadCriteria(const Field& f, WorkspaceCriteria& cr) {
    const Entries m = ReadMap(f, {"min_tension", "max_tension_ratio", "max_tension", "safety_factor",
                                  "min_stiffness", "stiffness_direction"});
    if (const Field* v = m.Find("min_tension")) cr.min_tension = ReadNumber(*v);
    if (const Field* v = m.Find("max_tension_ratio")) cr.max_tension_ratio = ReadNumber(*v);
    if (const Field* v = m.Find("max_tension")) cr.max_tension = ReadNumber(*v);
    if (const Field* v = m.Find("safety_factor")) cr.safety_factor = ReadNumber(*v);
    if (const Field* v = m.Find("min_stiffness")) cr.min_stiffness = ReadNumber(*v);
    if (const Field* v = m.Find("stiffness_direction")) cr.stiffness_direction = ReadDirection(*v);
  }

  /// One model name or a list of them (validated by Validate, which knows the names).
  void ReadWorkspaceModels(const Field& f, Workspace& w) {
    const std::string expected = std::string("one of ") + kWorkspaceModelNames + " or a list of them";
    std::vector<Field> items;
    if (f.node.IsSequence()) {
      items = ReadList(f, expected);
      if (items.empty()) Fail(f, expected, "an empty list");
    } else {
      items.push_back(f);
    }
    for (const Field& item : items) {
      if (!IsPlainScalar(item.node)) Fail(item, expected);
      w.models.push_back(item.node.Scalar());
    }
    const std::string& first = w.models.front();
    const std::optional<CableModel> cm = first == "straight_payload"
                                             ? std::optional<CableModel>(CableModel::kStraight)
                                             : CableModelFromString(first);
    if (!cm) Fail(items.front(), expected);
    w.cable_model = *cm;
  }

  void ReadLayout(const Field& f, TowerLayout& l) {
    const Entries m = ReadMap(f, {"type", "count", "diameter", "height", "phase", "center"});
    const Field& type = Require(m, "type", "'towers'");
    if (!IsPlainScalar(type.node) || type.node.Scalar() != "towers") Fail(type, "'towers'");
    l.listed = true;
    l.count = ReadInt(Require(m, "count", "an integer (number of towers)"));
    l.diameter = ReadNumber(Require(m, "diameter", "a number (m, D of the towers' circle)"));
    l.height = ReadNumber(Require(m, "height", "a number (m, world z of the tower tops)"));
    if (const Field* phase = m.Find("phase")) l.phase = ReadNumber(*phase);
    if (const Field* center = m.Find("center")) l.center = ReadNumbers(*center, 2, "[x, y] (m)");
  }

  /// workspace.sweep: a map parameter -> a list of values or {from, to, steps} (steps values
  /// from `from` to `to`, both included).
  void ReadSweep(const Field& f, Workspace& w) {
    const Entries m = ReadMap(f, {}, /*any_key=*/true);
    if (m.items.empty()) Fail(f, "a map of sweep parameters", "an empty map");
    const char* kExpected = "a list of numbers or {from, to, steps}";
    for (const auto& [name, value] : m.items) {
      SweepAxis axis;
      axis.parameter = name;
      if (value.node.IsSequence()) {
        for (const Field& item : ReadList(value, kExpected)) axis.values.push_back(ReadNumber(item));
      } else if (value.node.IsMap()) {
        const Entries range = ReadMap(value, {"from", "to", "steps"});
        const double from = ReadNumber(Require(range, "from", "a number"));
        const double to = ReadNumber(Require(range, "to", "a number"));
        const Field& steps_field = Require(range, "steps", "an integer >= 2 (values, both ends included)");
        const int steps = ReadInt(steps_field);
        if (steps < 2 || steps > limits::kMaxDesigns) {
          Fail(steps_field, "an integer in [2, " + std::to_string(limits::kMaxDesigns) + "]");
        }
        for (int k = 0; k < steps; ++k) {
          // Both ends exactly as written; the interior by linear interpolation.
          axis.values.push_back(k == steps - 1 ? to : from + (to - from) * k / (steps - 1));
        }
      } else {
        Fail(value, kExpected);
      }
      w.sweep.push_back(std::move(axis));
    }
  }

  void ReadWorkspace(const Field& f, Case& c) {
    const Entries m = ReadMap(f, {"region", "orientation", "criteria", "cable_model", "sampling", "samples",
                                  "seed", "layout", "sweep"});
    Workspace& w = c.workspace;
    w.listed = true;
    ReadRegion(Require(m, "region", "a map"), w.region);
    if (const Field* o = m.Find("orientation")) ReadOrientation(*o, c.end_effector.pose, w);
    if (const Field* cr = m.Find("criteria")) ReadCriteria(*cr, w.criteria);
    if (const Field* model = m.Find("cable_model")) ReadWorkspaceModels(*model, w);
    if (const Field* layout = m.Find("layout")) ReadLayout(*layout, w.layout);
    if (const Field* sweep = m.Find("sweep")) ReadSweep(*sweep, w);
    if (const Field* sampling = m.Find("sampling")) w.sampling = ReadString(*sampling);
    if (const Field* samples = m.Find("samples")) {
      const long long n = ReadInteger(*samples);
      if (n > std::numeric_limits<long>::max()) Fail(*samples, "an integer in the range of long");
      w.samples = static_cast<long>(n);
    }
    if (const Field* seed = m.Find("seed")) {
      const long long s = ReadInteger(*seed);
      if (s < 0) Fail(*seed, "a non-negative integer");
      w.seed = static_cast<unsigned long>(s);
    }
  }

  std::string file_;
  std::string base_dir_;
  bool point_mass_ = false;           ///< end_effector.type, once read
  std::map<std::string, int> lines_;  ///< key path -> 1-based line
};

}  // namespace

Case ParseCase(const std::string& yaml_text, const std::string& path_for_messages,
               const std::string& base_dir) {
  return Parser(path_for_messages, base_dir).Parse(yaml_text);
}

Case LoadCase(const std::string& path) {
  const std::string text = internal::ReadTextFile(path, limits::kMaxCaseFileBytes, "case file");
  std::string base_dir = std::filesystem::path(path).parent_path().string();
  if (base_dir.empty()) base_dir = ".";
  return ParseCase(text, path, base_dir);
}

}  // namespace cdpm
