// File: core/store/model_store.cc
//
// What both back ends share: the choice of back end by location, the option
// and label checks, and the calls built on the others.

#include "core/store/model_store.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/store/postgres_model_store.h"
#include "core/store/sqlite_model_store.h"

namespace discern::store {

bool ModelStore::IsPostgresLocation(const std::string& location) {
  return absl::StartsWith(location, "postgresql://") ||
         absl::StartsWith(location, "postgres://");
}

absl::StatusOr<std::unique_ptr<ModelStore>> ModelStore::Open(
    const std::string& location, const ModelStoreOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  if (IsPostgresLocation(location))
    return PostgresModelStore::Open(location, options);
  return SqliteModelStore::Open(location, options);
}

absl::Status Validate(const ModelStoreOptions& options) {
  if (options.busy_timeout_ms < 0 || options.busy_timeout_ms > 600000) {
    return absl::InvalidArgumentError(
        absl::StrCat("busy_timeout_ms must be in [0, 600000], got ",
                     options.busy_timeout_ms));
  }
  if (options.max_size_bytes < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_size_bytes must be >= 0, got ", options.max_size_bytes));
  }
  if (options.pool_size < 1 || options.pool_size > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "pool_size must be in [1, 64], got ", options.pool_size));
  }
  if (options.connect_timeout_s < 1 || options.connect_timeout_s > 600) {
    return absl::InvalidArgumentError(
        absl::StrCat("connect_timeout_s must be in [1, 600], got ",
                     options.connect_timeout_s));
  }
  return absl::OkStatus();
}

absl::Status ValidateLabel(const std::string& label) {
  if (label.empty() || label.size() > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("label: must have 1 to 256 bytes, got ", label.size()));
  }
  for (unsigned char c : label) {
    if (c < 0x20 || c == 0x7f)
      return absl::InvalidArgumentError(
          "label: must not contain control characters");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<ModelSummary>> ModelStore::List() const {
  DISCERN_ASSIGN_OR_RETURN(ModelListing listing, ListWithRevision());
  return std::move(listing.models);
}

absl::StatusOr<std::vector<recognition::ObjectModel>> ModelStore::GetAll()
    const {
  DISCERN_ASSIGN_OR_RETURN(std::vector<ModelSummary> all, List());
  std::vector<recognition::ObjectModel> out;
  for (const ModelSummary& s : all) {
    absl::StatusOr<recognition::ObjectModel> m = Get(s.id);
    if (m.status().code() == absl::StatusCode::kNotFound)
      continue;  // deleted in between
    if (!m.ok()) return m.status();
    out.push_back(*std::move(m));
  }
  return out;
}

}  // namespace discern::store
