// File: core/common/option_info.h
//
// The description of one option that a stage accepts by name (the service's
// parameter overrides): its name, default, range (closed unless
// min_exclusive), whether only whole
// numbers are accepted (booleans are 0 or 1), and a one-line doc with the unit.
// Stages list theirs (structure::ListStructureOptions,
// planes::ListTabletopOptions, ...) so that the server can publish them.

#ifndef DISCERN_CORE_COMMON_OPTION_INFO_H_
#define DISCERN_CORE_COMMON_OPTION_INFO_H_

#include <string>

namespace discern {

struct OptionInfo {
  std::string name;
  double default_value = 0.0;
  double min_value = 0.0;  // inclusive
  double max_value = 0.0;  // inclusive
  bool integer = false;    // only whole numbers are accepted
  std::string doc;
  bool min_exclusive = false;  // the range is (min_value, max_value]
};

}  // namespace discern

#endif  // DISCERN_CORE_COMMON_OPTION_INFO_H_
