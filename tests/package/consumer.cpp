// Uses the installed library the way a user would: load a bundled case, solve its statics.
#include <cstdio>
#include <string>

#include "cdpm/cdpm.hpp"  // the umbrella header must compile stand-alone for a consumer

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const cdpm::Case c = cdpm::LoadCase(std::string(argv[1]) + "/fast50m.yaml");
  const cdpm::StaticsResult r = cdpm::SolveInverseStatics(c, cdpm::StaticSettingsFromCase(c),
                                                          cdpm::Pose::FromVector(c.end_effector.pose));
  std::printf("consumer: %s, L1 = %.6f m\n", cdpm::ToString(r.status), r.ok() ? r.lengths(0) : 0.0);
  return r.ok() ? 0 : 1;
}
