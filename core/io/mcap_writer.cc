// File: core/io/mcap_writer.cc

#include "core/io/mcap_writer.h"

#include <lz4frame.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "core/io/internal/mcap_format.h"

namespace discern::io {
namespace {

// Little-endian record fields.
void U8(std::string* s, uint8_t v) { s->push_back(static_cast<char>(v)); }
void U16(std::string* s, uint16_t v) {
  for (int k = 0; k < 2; ++k) s->push_back(static_cast<char>(v >> (8 * k)));
}
void U32(std::string* s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s->push_back(static_cast<char>(v >> (8 * k)));
}
void U64(std::string* s, uint64_t v) {
  for (int k = 0; k < 8; ++k) s->push_back(static_cast<char>(v >> (8 * k)));
}
void Str(std::string* s, std::string_view v) {
  U32(s, static_cast<uint32_t>(v.size()));
  s->append(v);
}
std::string Record(uint8_t op, std::string_view content) {
  std::string r;
  r.reserve(content.size() + mcap::kRecordPrefix);
  U8(&r, op);
  U64(&r, content.size());
  r.append(content);
  return r;
}

absl::StatusOr<std::string> Compress(const std::string& data,
                                     const McapWriterOptions& options) {
  if (options.compression.empty()) return data;
  std::string out;
  if (options.compression == "zstd") {
    out.resize(ZSTD_compressBound(data.size()));
    const size_t n = ZSTD_compress(out.data(), out.size(), data.data(),
                                   data.size(), options.zstd_level);
    if (ZSTD_isError(n))
      return absl::InternalError(absl::StrCat("zstd: ", ZSTD_getErrorName(n)));
    out.resize(n);
    return out;
  }
  LZ4F_preferences_t prefs{};
  prefs.frameInfo.contentSize = data.size();
  out.resize(LZ4F_compressFrameBound(data.size(), &prefs));
  const size_t n = LZ4F_compressFrame(out.data(), out.size(), data.data(),
                                      data.size(), &prefs);
  if (LZ4F_isError(n))
    return absl::InternalError(absl::StrCat("lz4: ", LZ4F_getErrorName(n)));
  out.resize(n);
  return out;
}

}  // namespace

absl::Status Validate(const McapWriterOptions& options) {
  if (options.compression != "" && options.compression != "zstd" &&
      options.compression != "lz4") {
    return absl::InvalidArgumentError(
        absl::StrCat("compression: \"", options.compression,
                     "\"; use \"\", \"zstd\" or \"lz4\""));
  }
  if (options.chunk_bytes < 1024 || options.chunk_bytes > (uint64_t{1} << 30))
    return absl::InvalidArgumentError(absl::StrCat(
        "chunk_bytes: must be in 1 KiB..1 GiB, got ", options.chunk_bytes));
  if (options.zstd_level < 1 || options.zstd_level > 19)
    return absl::InvalidArgumentError(
        absl::StrCat("zstd_level: must be in 1..19, got ", options.zstd_level));
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<McapWriter>> McapWriter::Create(
    const std::string& path, const McapWriterOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr)
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": cannot create: ", std::strerror(errno)));
  std::unique_ptr<McapWriter> w(new McapWriter(f, path, options));
  std::string header;
  Str(&header, options.profile);
  Str(&header, "discern");
  DISCERN_RETURN_IF_ERROR(w->Put(
      std::string_view(reinterpret_cast<const char*>(mcap::kMagic.data()), 8)));
  DISCERN_RETURN_IF_ERROR(w->Put(Record(mcap::kOpHeader, header)));
  return w;
}

McapWriter::McapWriter(std::FILE* file, std::string path,
                       McapWriterOptions options)
    : file_(file), path_(std::move(path)), options_(std::move(options)) {}

McapWriter::~McapWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

absl::Status McapWriter::Put(std::string_view bytes) {
  if (file_ == nullptr)
    return absl::FailedPreconditionError(
        absl::StrCat(path_, ": already closed"));
  if (!bytes.empty() &&
      std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": write failed: ", std::strerror(errno)));
  offset_ += bytes.size();
  return absl::OkStatus();
}

absl::StatusOr<uint16_t> McapWriter::AddSchema(std::string_view name,
                                               std::string_view encoding,
                                               std::string_view data) {
  if (closed_)
    return absl::FailedPreconditionError(
        absl::StrCat(path_, ": already closed"));
  if (schema_records_.size() >= 65535)
    return absl::ResourceExhaustedError("more than 65535 schemas");
  const uint16_t id = static_cast<uint16_t>(schema_records_.size() + 1);
  std::string s;
  U16(&s, id);
  Str(&s, name);
  Str(&s, encoding);
  Str(&s, data);
  std::string record = Record(mcap::kOpSchema, s);
  // Outside any chunk, before every message that needs it.
  DISCERN_RETURN_IF_ERROR(FlushChunk());
  DISCERN_RETURN_IF_ERROR(Put(record));
  schema_records_.push_back(std::move(record));
  return id;
}

absl::StatusOr<uint16_t> McapWriter::AddChannel(
    std::string_view topic, std::string_view message_encoding,
    uint16_t schema_id, const std::map<std::string, std::string>& metadata) {
  if (closed_)
    return absl::FailedPreconditionError(
        absl::StrCat(path_, ": already closed"));
  if (schema_id > schema_records_.size())
    return absl::InvalidArgumentError(
        absl::StrCat("schema_id: ", schema_id, " was not added"));
  if (channel_records_.size() >= 65535)
    return absl::ResourceExhaustedError("more than 65535 channels");
  const uint16_t id = static_cast<uint16_t>(channel_records_.size() + 1);
  std::string s;
  U16(&s, id);
  U16(&s, schema_id);
  Str(&s, topic);
  Str(&s, message_encoding);
  std::string map;
  for (const auto& [k, v] : metadata) {
    Str(&map, k);
    Str(&map, v);
  }
  Str(&s, map);
  std::string record = Record(mcap::kOpChannel, s);
  DISCERN_RETURN_IF_ERROR(FlushChunk());
  DISCERN_RETURN_IF_ERROR(Put(record));
  channel_records_.push_back(std::move(record));
  channel_schema_.push_back(schema_id);
  return id;
}

absl::Status McapWriter::Write(uint16_t channel_id, uint64_t log_time_ns,
                               uint64_t publish_time_ns,
                               std::string_view data) {
  if (closed_)
    return absl::FailedPreconditionError(
        absl::StrCat(path_, ": already closed"));
  if (channel_id == 0 || channel_id > channel_records_.size())
    return absl::InvalidArgumentError(
        absl::StrCat("channel_id: ", channel_id, " was not added"));
  if (chunk_records_.empty()) chunk_start_ = chunk_end_ = log_time_ns;
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_records_.size());
  U8(&chunk_records_, mcap::kOpMessage);
  U64(&chunk_records_, 2 + 4 + 8 + 8 + data.size());
  U16(&chunk_records_, channel_id);
  U32(&chunk_records_,
      static_cast<uint32_t>(channel_counts_[channel_id]));  // sequence
  U64(&chunk_records_, log_time_ns);
  U64(&chunk_records_, publish_time_ns);
  chunk_records_.append(data);
  ++message_count_;
  ++channel_counts_[channel_id];
  first_time_ = std::min(first_time_, log_time_ns);
  last_time_ = std::max(last_time_, log_time_ns);
  if (chunk_records_.size() >= options_.chunk_bytes) return FlushChunk();
  return absl::OkStatus();
}

absl::Status McapWriter::FlushChunk() {
  if (chunk_records_.empty()) return absl::OkStatus();
  DISCERN_ASSIGN_OR_RETURN(std::string stored,
                           Compress(chunk_records_, options_));
  std::string c;
  U64(&c, chunk_start_);
  U64(&c, chunk_end_);
  U64(&c, chunk_records_.size());
  U32(&c, mcap::Crc32(chunk_records_));
  Str(&c, options_.compression);
  U64(&c, stored.size());
  c.append(stored);
  ChunkIndex index;
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = offset_;
  index.compressed_size = stored.size();
  index.uncompressed_size = chunk_records_.size();
  const std::string record = Record(mcap::kOpChunk, c);
  index.length = record.size();
  DISCERN_RETURN_IF_ERROR(Put(record));
  const uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    U16(&m, channel);
    U32(&m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      U64(&m, time);
      U64(&m, at);
    }
    index.message_index_offsets[channel] = offset_;
    DISCERN_RETURN_IF_ERROR(Put(Record(mcap::kOpMessageIndex, m)));
  }
  index.message_index_length = offset_ - indexes_start;
  chunks_.push_back(std::move(index));
  chunk_records_.clear();
  chunk_index_.clear();
  return absl::OkStatus();
}

absl::Status McapWriter::Close() {
  if (closed_) return absl::OkStatus();
  DISCERN_RETURN_IF_ERROR(FlushChunk());
  closed_ = true;
  std::string data_end;
  U32(&data_end, 0);  // no data section CRC
  DISCERN_RETURN_IF_ERROR(Put(Record(mcap::kOpDataEnd, data_end)));
  const uint64_t summary_start = offset_;
  std::string summary;
  for (const std::string& r : schema_records_) summary += r;
  for (const std::string& r : channel_records_) summary += r;
  std::string stats;
  U64(&stats, message_count_);
  U16(&stats, static_cast<uint16_t>(schema_records_.size()));
  U32(&stats, static_cast<uint32_t>(channel_records_.size()));
  U32(&stats, 0);  // attachments
  U32(&stats, 0);  // metadata
  U32(&stats, static_cast<uint32_t>(chunks_.size()));
  U64(&stats, message_count_ > 0 ? first_time_ : 0);
  U64(&stats, last_time_);
  std::string counts;
  for (const auto& [channel, n] : channel_counts_) {
    U16(&counts, channel);
    U64(&counts, n);
  }
  Str(&stats, counts);
  summary += Record(mcap::kOpStatistics, stats);
  for (const ChunkIndex& c : chunks_) {
    std::string r;
    U64(&r, c.start_time);
    U64(&r, c.end_time);
    U64(&r, c.offset);
    U64(&r, c.length);
    std::string offsets;
    for (const auto& [channel, at] : c.message_index_offsets) {
      U16(&offsets, channel);
      U64(&offsets, at);
    }
    Str(&r, offsets);
    U64(&r, c.message_index_length);
    Str(&r, options_.compression);
    U64(&r, c.compressed_size);
    U64(&r, c.uncompressed_size);
    summary += Record(mcap::kOpChunkIndex, r);
  }
  DISCERN_RETURN_IF_ERROR(Put(summary));
  std::string footer;
  U8(&footer, mcap::kOpFooter);
  U64(&footer, 20);
  U64(&footer, summary_start);
  U64(&footer, 0);  // no summary offsets
  // The CRC covers the summary and the footer up to the CRC itself.
  U32(&footer, mcap::Crc32(footer, mcap::Crc32(summary)));
  DISCERN_RETURN_IF_ERROR(Put(footer));
  DISCERN_RETURN_IF_ERROR(Put(
      std::string_view(reinterpret_cast<const char*>(mcap::kMagic.data()), 8)));
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0)
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": close failed: ", std::strerror(errno)));
  return absl::OkStatus();
}

}  // namespace discern::io
