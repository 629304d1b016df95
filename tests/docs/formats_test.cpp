// docs/formats.md keeps the public format contract (../shared/spec/formats.md, snapshot in
// tests/docs/formats_spec.md): every key and column the contract names must still be named in
// docs/formats.md, which is where the project documents its own keys from now on.
//
// What counts as "named" (both files are read the same way):
// - YAML key paths of the ```yaml blocks, e.g. `end_effector.inertia`, `cables[].anchor`,
//   `drive.pose_path.statics` (whole-line comments `# key:` are read as keys: the contract shows
//   alternatives commented out); the contract's paths must all be docs paths.
// - JSON keys of the ```json blocks (`"format":`, `"error_after":`, ...).
// - CSV columns of the plain ``` blocks (`t,L1,L2,...,Ln`).
// - Names inside backticks in the prose and tables (`cable_damping`, `coefficient`, `T1..Tn`,
//   `Kxx,Kyy,...`), split at commas, spaces and braces; the contract's names must each be a
//   name of the docs (a backticked name, a YAML key, a JSON key or a CSV column there).
#include <algorithm>
#include <cctype>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

namespace {

struct Names {
  std::set<std::string> yaml_paths;   ///< key paths of the ```yaml blocks
  std::set<std::string> json_keys;    ///< keys of the ```json blocks
  std::set<std::string> csv_columns;  ///< columns of the plain ``` blocks
  std::set<std::string> backticked;   ///< names inside `...` outside the fenced blocks

  /// Everything that counts as a name when the contract's backticked names are looked up.
  std::set<std::string> All() const {
    std::set<std::string> all = backticked;
    all.insert(json_keys.begin(), json_keys.end());
    all.insert(csv_columns.begin(), csv_columns.end());
    for (const std::string& p : yaml_paths) {
      all.insert(p.substr(p.find_last_of('.') + 1));  // the key itself
    }
    return all;
  }
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) FAIL("cannot read " << path << " (the format contract or its documentation is missing)");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Names of one backticked span: split at anything that cannot be part of a key, a column or a
/// range like T1..Tn; keep what starts with a letter, '_' or '-' (drops numbers such as 0.0).
void AddSpanNames(const std::string& span, std::set<std::string>& out) {
  std::string token;
  auto flush = [&] {
    while (!token.empty() && token.back() == '.') token.pop_back();
    if (!token.empty() &&
        (std::isalpha(static_cast<unsigned char>(token[0])) || token[0] == '_' || token[0] == '-')) {
      out.insert(token);
    }
    token.clear();
  };
  for (const char ch : span) {
    if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '-') {
      token += ch;
    } else {
      flush();
    }
  }
  flush();
}

/// YAML key paths of one block, by indentation; a list item `- key:` adds a `[]` level.
void AddYamlPaths(const std::vector<std::string>& lines, std::set<std::string>& out) {
  static const std::regex kKey(R"(^( *)(- +)?([A-Za-z_][A-Za-z0-9_]*):( |$))");
  static const std::regex kCommented(R"(^( *)# ?(.*)$)");
  struct Level {
    int indent;
    std::string name;
  };
  std::vector<Level> stack;
  for (std::string line : lines) {
    std::smatch m;
    if (std::regex_match(line, m, kCommented)) line = m[1].str() + m[2].str();  // `# key:` alternatives
    if (!std::regex_search(line, m, kKey)) continue;
    const int indent = static_cast<int>(m[1].length());
    const bool item = m[2].matched;
    const int key_indent = item ? indent + static_cast<int>(m[2].length()) : indent;
    const int pop_from = item ? indent : key_indent;
    while (!stack.empty() && stack.back().indent >= pop_from) stack.pop_back();
    if (item) {
      std::string& parent = stack.empty() ? stack.emplace_back(Level{-1, ""}).name : stack.back().name;
      if (parent.size() < 2 || parent.compare(parent.size() - 2, 2, "[]") != 0) parent += "[]";
      stack.push_back({indent, ""});  // the item's own level: pops the `[]` at the next item
    }
    stack.push_back({key_indent, m[3].str()});
    std::string path;
    for (const Level& l : stack) {
      if (l.name.empty()) continue;
      if (!path.empty()) path += '.';
      path += l.name;
    }
    out.insert(path);
  }
}

Names ParseNames(const std::string& text) {
  Names n;
  std::istringstream in(text);
  std::string line, fence, prose;
  std::vector<std::string> block;
  bool in_block = false;
  static const std::regex kJsonKey(R"re("([A-Za-z_][A-Za-z0-9_]*)"\s*:)re");
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("```", 0) == 0) {
      if (!in_block) {
        in_block = true;
        fence = line.substr(3);
        block.clear();
        continue;
      }
      in_block = false;
      if (fence == "yaml") {
        AddYamlPaths(block, n.yaml_paths);
      } else if (fence == "json") {
        for (const std::string& b : block) {
          for (std::sregex_iterator it(b.begin(), b.end(), kJsonKey), end; it != end; ++it) {
            n.json_keys.insert((*it)[1].str());
          }
        }
      } else if (fence.empty()) {
        for (const std::string& b : block) {
          if (b.find(',') == std::string::npos) continue;  // a CSV header lists its columns
          std::stringstream cells(b);
          std::string cell;
          while (std::getline(cells, cell, ',')) {
            cell.erase(0, cell.find_first_not_of(' '));
            cell.erase(cell.find_last_not_of(' ') + 1);
            if (!cell.empty() && cell != "...") n.csv_columns.insert(cell);
          }
        }
      }
      continue;
    }
    if (in_block) {
      block.push_back(line);
    } else {
      prose += line + '\n';
    }
  }
  // Inline code may run over a line break (`Kxx,Kyy,Kzz,\nKxy,...`): scan the prose as a whole.
  for (std::size_t open = prose.find('`'); open != std::string::npos;) {
    const std::size_t close = prose.find('`', open + 1);
    if (close == std::string::npos) break;
    AddSpanNames(prose.substr(open + 1, close - open - 1), n.backticked);
    open = prose.find('`', close + 1);
  }
  return n;
}

/// The contract's names that the docs no longer name, as "kind: name" lines.
std::vector<std::string> Missing(const Names& spec, const Names& docs) {
  std::vector<std::string> missing;
  for (const std::string& p : spec.yaml_paths) {
    if (!docs.yaml_paths.count(p)) missing.push_back("yaml key: " + p);
  }
  for (const std::string& k : spec.json_keys) {
    if (!docs.json_keys.count(k)) missing.push_back("json key: " + k);
  }
  const std::set<std::string> all = docs.All();
  for (const std::string& c : spec.csv_columns) {
    if (!all.count(c)) missing.push_back("csv column: " + c);
  }
  for (const std::string& b : spec.backticked) {
    if (!all.count(b)) missing.push_back("name: " + b);
  }
  return missing;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += "\n  " + x;
  return s;
}

std::string RemoveLinesContaining(std::string text, const std::string& needle) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line)) {
    if (line.find(needle) == std::string::npos) out += line + '\n';
  }
  return out;
}

}  // namespace

TEST_CASE("formats.md keeps every key and column of the format contract", "[docs]") {
  const std::string spec_text = ReadFile(CDPM_FORMATS_SPEC);
  const std::string docs_text = ReadFile(CDPM_FORMATS_DOC);
  const Names spec = ParseNames(spec_text);
  INFO("contract: " << CDPM_FORMATS_SPEC << "\ndocs: " << CDPM_FORMATS_DOC);
  // A parser that finds nothing would pass vacuously: the contract names at least these many.
  REQUIRE(spec.yaml_paths.size() >= 50);
  REQUIRE(spec.json_keys.size() >= 15);
  REQUIRE(spec.csv_columns.size() >= 3);
  REQUIRE(spec.backticked.size() >= 50);
  for (const char* path : {"end_effector.inertia", "cable_types.steel.breaking_load", "cables[].anchor",
                           "cables[].nodes", "drive.pose_path.waypoints", "workspace.region.z_range",
                           "initial_state.velocity", "simulation.integrator"}) {
    CHECK(spec.yaml_paths.count(path) == 1);
  }
  for (const char* name : {"cable_damping", "body_cda", "sensor_latency", "seconds", "T1..Tn", "Kxy",
                           "cable_types.NAME.effects", "none", "ambiguous"}) {
    CHECK(spec.backticked.count(name) == 1);
  }
  CHECK(spec.json_keys.count("error_after") == 1);
  CHECK(spec.csv_columns.count("Ln") == 1);

  const std::vector<std::string> missing = Missing(spec, ParseNames(docs_text));
  INFO("named by the contract, no longer named in docs/formats.md:" << Join(missing));
  CHECK(missing.empty());
}

TEST_CASE("the formats check fails when docs/formats.md drops a key, a column or an effect", "[docs]") {
  const Names spec = ParseNames(ReadFile(CDPM_FORMATS_SPEC));
  const std::string docs = ReadFile(CDPM_FORMATS_DOC);
  REQUIRE(Missing(spec, ParseNames(docs)).empty());

  const std::vector<std::string> no_breaking =
      Missing(spec, ParseNames(RemoveLinesContaining(docs, "breaking_load")));
  CHECK(std::count(no_breaking.begin(), no_breaking.end(), "yaml key: cable_types.steel.breaking_load") == 1);

  const std::vector<std::string> no_latency =
      Missing(spec, ParseNames(RemoveLinesContaining(docs, "sensor_latency")));
  CHECK(std::count(no_latency.begin(), no_latency.end(), "name: sensor_latency") == 1);

  const std::vector<std::string> no_header =
      Missing(spec, ParseNames(RemoveLinesContaining(docs, "t,L1,L2")));
  CHECK(std::count(no_header.begin(), no_header.end(), "csv column: L2") == 1);

  const std::vector<std::string> no_json =
      Missing(spec, ParseNames(RemoveLinesContaining(docs, "\"error_after\"")));
  CHECK(std::count(no_json.begin(), no_json.end(), "json key: error_after") == 1);
}

TEST_CASE("the formats parser reads nested YAML paths, list items and commented alternatives", "[docs]") {
  const Names n = ParseNames(
      "# t\n"
      "```yaml\n"
      "a:\n"
      "  b: 1            # note: not a key\n"
      "  c:\n"
      "    d: [1, 2]\n"
      "items:\n"
      "  - name: x\n"
      "    type: y\n"
      "  - name: z\n"
      "drive:\n"
      "  lengths: f.csv\n"
      "  # path:\n"
      "  #   statics: catenary\n"
      "top: 2\n"
      "```\n"
      "Text `k1`, `{L1: 0.0, L3: 0.0}` and `Kxx,Kyy,\nKzz` then `--opt` and `T1..Tn`.\n"
      "```\n"
      "t,L1,...,Ln\n"
      "```\n"
      "```json\n"
      "{\"format\": \"r\", \"baseline\": {\"error\": 0.0}}\n"
      "```\n");
  CHECK(n.yaml_paths == std::set<std::string>{"a", "a.b", "a.c", "a.c.d", "items", "items[].name",
                                              "items[].type", "drive", "drive.lengths", "drive.path",
                                              "drive.path.statics", "top"});
  CHECK(n.backticked == std::set<std::string>{"k1", "L1", "L3", "Kxx", "Kyy", "Kzz", "--opt", "T1..Tn"});
  CHECK(n.csv_columns == std::set<std::string>{"t", "L1", "Ln"});
  CHECK(n.json_keys == std::set<std::string>{"format", "baseline", "error"});
}
