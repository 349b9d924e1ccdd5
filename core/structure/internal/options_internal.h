// File: core/structure/internal/options_internal.h
//
// The option table's range check, shared by SetStructureOption and
// Validate(StructureOptions).

#ifndef DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_
#define DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_

#include <string_view>

#include "absl/status/status.h"
#include "core/structure/structure.h"

namespace discern::structure {

// kNotFound for an unknown name; kInvalidArgument naming it when `value` is
// outside its range or fractional for an integer option.
absl::Status CheckOptionRange(std::string_view name, double value);

// CheckOptionRange for every field of `options`.
absl::Status ValidateRanges(const StructureOptions& options);

}  // namespace discern::structure

#endif  // DISCERN_CORE_STRUCTURE_INTERNAL_OPTIONS_INTERNAL_H_
