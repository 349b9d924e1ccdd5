// File: core/planes/internal/option_table.h
//
// A table of named numeric option fields, so that one list gives each pipeline
// its Validate(), its Set...Option() by name and its List...Options() with
// defaults, ranges and docs.

#ifndef DISCERN_CORE_PLANES_INTERNAL_OPTION_TABLE_H_
#define DISCERN_CORE_PLANES_INTERNAL_OPTION_TABLE_H_

#include <cmath>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/planes/plane_segmentation.h"

namespace discern::planes_internal {

template <typename Options>
struct OptionField {
  std::string name;
  double min_value;
  double max_value;
  bool integer;
  std::string doc;
  std::function<double(const Options&)> get;
  std::function<void(Options&, double)> set;
};

// A field bound to a member (float, double, int, bool or uint64_t) through an
// accessor.
template <typename Options, typename Access>
OptionField<Options> Field(std::string name, double min_value, double max_value,
                           std::string doc, Access access) {
  using T = std::remove_reference_t<decltype(access(std::declval<Options&>()))>;
  constexpr bool kInteger = std::is_integral_v<T>;
  return OptionField<Options>{
      std::move(name),
      min_value,
      max_value,
      kInteger,
      std::move(doc),
      [access](const Options& o) {
        return static_cast<double>(access(const_cast<Options&>(o)));
      },
      [access](Options& o, double v) { access(o) = static_cast<T>(v); }};
}

template <typename Options>
absl::Status CheckValue(const OptionField<Options>& f, double value,
                        const char* prefix) {
  if (!std::isfinite(value) || value < f.min_value || value > f.max_value) {
    return absl::InvalidArgumentError(
        absl::StrCat(prefix, f.name, ": ", value, " is outside [", f.min_value,
                     ", ", f.max_value, "] (", f.doc, ")"));
  }
  if (f.integer && value != std::floor(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat(prefix, f.name, ": ", value, " is not an integer"));
  }
  return absl::OkStatus();
}

template <typename Options>
absl::Status ValidateFields(const std::vector<OptionField<Options>>& table,
                            const Options& options, const char* prefix) {
  for (const OptionField<Options>& f : table) {
    if (absl::Status s = CheckValue(f, f.get(options), prefix); !s.ok())
      return s;
  }
  return absl::OkStatus();
}

template <typename Options>
absl::Status SetField(const std::vector<OptionField<Options>>& table,
                      Options& options, std::string_view name, double value,
                      const char* prefix) {
  for (const OptionField<Options>& f : table) {
    if (f.name != name) continue;
    if (absl::Status s = CheckValue(f, value, prefix); !s.ok()) return s;
    f.set(options, value);
    return absl::OkStatus();
  }
  std::string known;
  for (const OptionField<Options>& f : table)
    absl::StrAppend(&known, known.empty() ? "" : ", ", f.name);
  return absl::InvalidArgumentError(absl::StrCat(
      prefix, "unknown option '", std::string(name), "' (known: ", known, ")"));
}

template <typename Options>
std::vector<planes::OptionInfo> ListFields(
    const std::vector<OptionField<Options>>& table) {
  const Options defaults{};
  std::vector<planes::OptionInfo> out;
  for (const OptionField<Options>& f : table) {
    out.push_back(
        {f.name, f.get(defaults), f.min_value, f.max_value, f.integer, f.doc});
  }
  return out;
}

}  // namespace discern::planes_internal

#endif  // DISCERN_CORE_PLANES_INTERNAL_OPTION_TABLE_H_
