// File: core/structure/structure_options.h
//
// StructureOptions by name, for the service's documented parameter overrides:
// every field has a name (the field's own), a default, a range and a one-line
// doc.
//
//   StructureOptions o;
//   DISCERN_RETURN_IF_ERROR(SetStructureOption(o, "image_k_min", 100));
//   for (const OptionInfo& info : ListStructureOptions()) std::cout <<
//   info.name << "\n";

#ifndef DISCERN_CORE_STRUCTURE_STRUCTURE_OPTIONS_H_
#define DISCERN_CORE_STRUCTURE_STRUCTURE_OPTIONS_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/common/option_info.h"
#include "core/structure/structure.h"

namespace discern::structure {

using ::discern::OptionInfo;  // core/common/option_info.h

// Every option, in declaration order.
std::vector<OptionInfo> ListStructureOptions();

// Sets one option. kNotFound for an unknown name; kInvalidArgument naming the
// option when the value is out of its range, not finite, or not a whole number
// for an integer option. `options` is unchanged on error.
absl::Status SetStructureOption(StructureOptions& options,
                                std::string_view name, double value);

// The current value of an option by name; kNotFound for an unknown name.
absl::StatusOr<double> GetStructureOption(const StructureOptions& options,
                                          std::string_view name);

}  // namespace discern::structure

#endif  // DISCERN_CORE_STRUCTURE_STRUCTURE_OPTIONS_H_
