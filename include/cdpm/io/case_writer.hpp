#pragma once
/// @file
/// Writes a case file with candidate corrections applied (cdpm_compare --write-case): the
/// original YAML with `effects.NAME.PARAMETER` set, or the parameter changed (EA, rho: every
/// cable type scaled by 1 + x; mass scaled; pose_offset_z: anchors lowered by x). Comments of
/// the original are not kept; a header comment says what was changed. Written atomically.

#include <string>
#include <vector>

namespace cdpm {

struct CaseChange {
  std::string name;       ///< effect key or parameter name (see compare/static_compare.hpp)
  std::string parameter;  ///< effect parameter, or relative_change / offset
  double value = 0.0;
};

/// @throws cdpm::Error if the original cannot be read or the output cannot be written.
void WriteCaseWithChanges(const std::string& original_path, const std::vector<CaseChange>& changes,
                          const std::string& out_path);

}  // namespace cdpm
