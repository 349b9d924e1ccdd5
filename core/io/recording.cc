// File: core/io/recording.cc
//
// The MCAP reader (see recording.h); the rosbag2 sqlite3 reader is in
// rosbag2_sqlite.cc.

#include "core/io/recording.h"

#include <bzlib.h>
#include <fcntl.h>
#include <lz4frame.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <utility>

#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/common/status_macros.h"
#include "core/io/internal/mcap_format.h"

namespace discern::io {

absl::Status Validate(const RecordingOptions& options) {
  if (options.max_block_bytes < 1 ||
      options.max_block_bytes > (uint64_t{1} << 40)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_block_bytes: must be in 1..2^40, got ", options.max_block_bytes));
  }
  return absl::OkStatus();
}

std::string NormalizeRosType(std::string_view type) {
  return absl::StrReplaceAll(absl::string_view(type.data(), type.size()),
                             {{"/msg/", "/"}});
}

MessageEncoding MessageEncodingFromName(std::string_view name) {
  if (name == "cdr") return MessageEncoding::kCdr;
  if (name == "ros1") return MessageEncoding::kRos1;
  return MessageEncoding::kOther;
}

std::string Recording::DescribeTopics() const {
  if (topics_.empty()) return "  (no topics)\n";
  std::string out;
  for (const RecordingTopic& t : topics_) {
    absl::StrAppend(&out, "  ", t.name, " (", t.type, ", ", t.encoding_name,
                    ", ", t.message_count, " messages)\n");
  }
  return out;
}

namespace {

// ---- bytes ----

// Random access to the file's bytes (a file descriptor, or memory).
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual uint64_t size() const = 0;
  // Exactly `n` bytes at `offset`; the caller has checked the range.
  virtual absl::StatusOr<std::string> Read(uint64_t offset,
                                           uint64_t n) const = 0;
};

class MemorySource final : public ByteSource {
 public:
  explicit MemorySource(std::string bytes) : bytes_(std::move(bytes)) {}
  uint64_t size() const override { return bytes_.size(); }
  absl::StatusOr<std::string> Read(uint64_t offset, uint64_t n) const override {
    if (offset > bytes_.size() || n > bytes_.size() - offset)
      return absl::DataLossError("read past the end of the bytes");
    return bytes_.substr(offset, n);
  }

 private:
  std::string bytes_;
};

class FileSource final : public ByteSource {
 public:
  static absl::StatusOr<std::unique_ptr<FileSource>> Open(
      const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      if (errno == ENOENT)
        return absl::NotFoundError(absl::StrCat(path, ": no such file"));
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": cannot open: ", std::strerror(errno)));
    }
    struct stat st;
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": not a regular file"));
    }
    return std::unique_ptr<FileSource>(
        new FileSource(fd, static_cast<uint64_t>(st.st_size), path));
  }
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  absl::StatusOr<std::string> Read(uint64_t offset, uint64_t n) const override {
    std::string out(n, '\0');
    uint64_t done = 0;
    while (done < n) {
      const ssize_t got = ::pread(fd_, out.data() + done, n - done,
                                  static_cast<off_t>(offset + done));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        return absl::DataLossError(absl::StrCat(
            path_, ": cannot read ", n, " bytes at offset ", offset,
            got < 0 ? absl::StrCat(": ", std::strerror(errno))
                    : std::string(" (the file got shorter)")));
      }
      done += static_cast<uint64_t>(got);
    }
    return out;
  }

 private:
  FileSource(int fd, uint64_t size, std::string path)
      : fd_(fd), size_(size), path_(std::move(path)) {}
  int fd_;
  uint64_t size_;
  std::string path_;
};

// ---- MCAP records ----

using mcap::Crc32;
using mcap::kFooterRecord;
using mcap::kOpChannel;
using mcap::kOpChunk;
using mcap::kOpChunkIndex;
using mcap::kOpDataEnd;
using mcap::kOpFooter;
using mcap::kOpMessage;
using mcap::kOpSchema;
using mcap::kRecordPrefix;
constexpr const std::array<uint8_t, 8>& kMcapMagic = mcap::kMagic;

// Little-endian fields of one record's content; every read checks the bytes
// left, and the first failure sticks.
class Fields {
 public:
  explicit Fields(std::string_view data) : data_(data) {}
  bool ok() const { return ok_; }
  size_t pos() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  uint8_t U8() { return static_cast<uint8_t>(Int(1)); }
  uint16_t U16() { return static_cast<uint16_t>(Int(2)); }
  uint32_t U32() { return static_cast<uint32_t>(Int(4)); }
  uint64_t U64() { return Int(8); }
  std::string_view Bytes(uint64_t n) {
    if (!ok_ || n > remaining()) {
      ok_ = false;
      return {};
    }
    std::string_view out = data_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  std::string_view String() { return Bytes(U32()); }
  std::string_view Rest() { return Bytes(remaining()); }

 private:
  uint64_t Int(int n) {
    if (!ok_ || static_cast<size_t>(n) > remaining()) {
      ok_ = false;
      return 0;
    }
    uint64_t v = 0;
    for (int k = n - 1; k >= 0; --k)
      v = (v << 8) | static_cast<uint8_t>(data_[pos_ + k]);
    pos_ += n;
    return v;
  }
  std::string_view data_;
  size_t pos_ = 0;
  bool ok_ = true;
};

struct Schema {
  std::string name;
  std::string encoding;
};
struct Channel {
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
};

struct ChunkInfo {
  uint64_t record_offset = 0;   // of the chunk record in the file
  uint64_t records_offset = 0;  // of its compressed records in the file
  uint64_t records_size = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
};

// Chunks of records, compressed ("" none, "zstd", "lz4" frames, "bz2"), read
// on demand and cached: the part MCAP files and ROS 1 bags share.
class ChunkedRecording : public Recording {
 public:
  absl::StatusOr<std::string> ReadPrefix(const RecordingMessage& m,
                                         uint64_t max_bytes) const override {
    const uint64_t n = std::min(m.size, max_bytes);
    if (m.block < 0) {
      if (m.offset > source_->size() || m.size > source_->size() - m.offset)
        return absl::DataLossError(absl::StrCat(path_, ": message at byte ",
                                                m.offset, " is past the end"));
      return source_->Read(m.offset, n);
    }
    if (static_cast<size_t>(m.block) >= chunks_.size())
      return absl::InvalidArgumentError(
          absl::StrCat(path_, ": no chunk ", m.block));
    std::shared_ptr<const std::string> chunk;
    DISCERN_ASSIGN_OR_RETURN(chunk, CachedChunk(static_cast<size_t>(m.block)));
    if (m.offset > chunk->size() || m.size > chunk->size() - m.offset)
      return absl::DataLossError(
          absl::StrCat(path_, ": message past the end of chunk ", m.block));
    return chunk->substr(m.offset, n);
  }

 protected:
  ChunkedRecording(std::unique_ptr<ByteSource> source, std::string path,
                   const RecordingOptions& options)
      : source_(std::move(source)), options_(options) {
    path_ = std::move(path);
  }

  absl::StatusOr<std::string> Decompress(const ChunkInfo& c) const {
    DISCERN_ASSIGN_OR_RETURN(std::string stored,
                             source_->Read(c.records_offset, c.records_size));
    if (c.compression.empty()) {
      if (stored.size() != c.uncompressed_size)
        return absl::InvalidArgumentError(
            absl::StrCat("uncompressed chunk of ", stored.size(),
                         " bytes claims ", c.uncompressed_size));
      return stored;
    }
    // The output grows with what the decoder really produces, up to the
    // declared size, so a small chunk that claims a huge size costs nothing.
    std::string out;
    out.resize(static_cast<size_t>(
        std::min<uint64_t>(c.uncompressed_size, stored.size() * 4 + 65536)));
    size_t produced = 0;
    if (c.compression == "zstd") {
      std::unique_ptr<ZSTD_DStream, size_t (*)(ZSTD_DStream*)> ds(
          ZSTD_createDStream(), ZSTD_freeDStream);
      if (ds == nullptr)
        return absl::ResourceExhaustedError("zstd: out of memory");
      ZSTD_initDStream(ds.get());
      ZSTD_inBuffer in{stored.data(), stored.size(), 0};
      uint8_t probe = 0;
      while (true) {
        // Full at the declared size: one more byte of output would be too much.
        const bool full =
            produced == out.size() && out.size() >= c.uncompressed_size;
        if (produced == out.size() && !full)
          out.resize(static_cast<size_t>(
              std::min<uint64_t>(c.uncompressed_size, out.size() * 2)));
        ZSTD_outBuffer o =
            full ? ZSTD_outBuffer{&probe, 1, 0}
                 : ZSTD_outBuffer{out.data(), out.size(), produced};
        const size_t in_before = in.pos, out_before = o.pos;
        const size_t ret = ZSTD_decompressStream(ds.get(), &o, &in);
        if (ZSTD_isError(ret))
          return absl::InvalidArgumentError(
              absl::StrCat("zstd: ", ZSTD_getErrorName(ret)));
        if (full && o.pos > 0)
          return absl::InvalidArgumentError(
              "zstd: more data than the chunk's uncompressed_size");
        if (!full) produced = o.pos;
        if (ret == 0 && in.pos == in.size) break;  // every frame complete
        const bool room_left = full || o.pos < o.size;
        if (in.pos == in.size && room_left)
          return absl::InvalidArgumentError(
              "zstd: the compressed data ends inside a frame");
        if (in.pos == in_before && o.pos == out_before)
          return absl::InvalidArgumentError(
              "zstd: the decoder makes no progress");
      }
    } else if (c.compression == "bz2") {
      // ROS 1 bags: the declared size is the exact output size.
      out.resize(static_cast<size_t>(c.uncompressed_size));
      unsigned int n = static_cast<unsigned int>(out.size());
      const int rc =
          BZ2_bzBuffToBuffDecompress(out.data(), &n, stored.data(),
                                     static_cast<unsigned int>(stored.size()),
                                     /*small=*/0, /*verbosity=*/0);
      if (rc != BZ_OK)
        return absl::InvalidArgumentError(absl::StrCat(
            "bz2: error ", rc,
            " (corrupt or cut data, or more than the declared size)"));
      produced = n;
    } else {  // lz4 frame
      LZ4F_dctx* dctx = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION)))
        return absl::ResourceExhaustedError("lz4: out of memory");
      size_t in_pos = 0;
      size_t hint = 1;
      while (in_pos < stored.size()) {
        if (produced == out.size()) {
          if (out.size() >= c.uncompressed_size) {
            LZ4F_freeDecompressionContext(dctx);
            return absl::InvalidArgumentError(
                "lz4: more data than the chunk's uncompressed_size");
          }
          out.resize(static_cast<size_t>(
              std::min<uint64_t>(c.uncompressed_size, out.size() * 2)));
        }
        size_t out_n = out.size() - produced;
        size_t in_n = stored.size() - in_pos;
        hint = LZ4F_decompress(dctx, out.data() + produced, &out_n,
                               stored.data() + in_pos, &in_n, nullptr);
        if (LZ4F_isError(hint)) {
          LZ4F_freeDecompressionContext(dctx);
          return absl::InvalidArgumentError(
              absl::StrCat("lz4: ", LZ4F_getErrorName(hint)));
        }
        produced += out_n;
        in_pos += in_n;
        if (in_n == 0 && out_n == 0)
          break;  // no progress: stop rather than spin
        if (hint == 0 && in_pos == stored.size()) break;
      }
      LZ4F_freeDecompressionContext(dctx);
      if (hint != 0)
        return absl::InvalidArgumentError(
            "lz4: the compressed data ends inside a frame");
    }
    if (produced != c.uncompressed_size)
      return absl::InvalidArgumentError(
          absl::StrCat("decompressed to ", produced,
                       " bytes, the chunk declares ", c.uncompressed_size));
    out.resize(produced);
    return out;
  }

  // The last two chunks read are kept: colour and depth of one frame usually
  // share a chunk, and a frame's messages at most straddle two.
  absl::StatusOr<std::shared_ptr<const std::string>> CachedChunk(
      size_t index) const {
    std::lock_guard<std::mutex> lock(cache_mu_);
    for (const auto& [i, data] : cache_) {
      if (i == index) return data;
    }
    absl::StatusOr<std::string> records = Decompress(chunks_[index]);
    if (!records.ok()) return records.status();
    auto data = std::make_shared<const std::string>(*std::move(records));
    if (cache_.size() >= 2) cache_.erase(cache_.begin());
    cache_.emplace_back(index, data);
    return data;
  }

  std::unique_ptr<ByteSource> source_;
  RecordingOptions options_;
  std::vector<ChunkInfo> chunks_;
  mutable std::mutex cache_mu_;
  mutable std::vector<std::pair<size_t, std::shared_ptr<const std::string>>>
      cache_;
};

class McapRecording final : public ChunkedRecording {
 public:
  McapRecording(std::unique_ptr<ByteSource> source, std::string path,
                const RecordingOptions& options)
      : ChunkedRecording(std::move(source), std::move(path), options) {}

  std::string format() const override { return "mcap"; }

  absl::Status Load() {
    const uint64_t size = source_->size();
    if (size < kMcapMagic.size())
      return Fail(0, "too short to be MCAP (no magic)");
    DISCERN_ASSIGN_OR_RETURN(std::string head,
                             source_->Read(0, kMcapMagic.size()));
    if (std::memcmp(head.data(), kMcapMagic.data(), kMcapMagic.size()) != 0)
      return Fail(
          0, "not an MCAP file (bad magic; MCAP starts with \\x89MCAP0\\r\\n)");
    bool indexed = false;
    DISCERN_ASSIGN_OR_RETURN(indexed, LoadSummary());
    if (!indexed) DISCERN_RETURN_IF_ERROR(ScanDataSection());
    // Topics in channel-id order; message counts.
    std::map<uint16_t, int> topic_of;
    for (const auto& [id, channel] : channels_) {
      (void)channel;
      topic_of[id] = -1;
    }
    for (RecordingMessage& m : messages_) {
      const uint16_t id = static_cast<uint16_t>(m.topic);
      int& t = topic_of[id];
      if (t < 0) {
        t = static_cast<int>(topics_.size());
        RecordingTopic topic;
        const Channel& c = channels_[id];
        topic.name = c.topic;
        auto s = schemas_.find(c.schema_id);
        topic.type = s != schemas_.end() ? NormalizeRosType(s->second.name)
                                         : "(no schema)";
        topic.encoding_name = c.message_encoding;
        topic.encoding = MessageEncodingFromName(c.message_encoding);
        topics_.push_back(std::move(topic));
      }
      m.topic = t;
      ++topics_[t].message_count;
    }
    // Channels that have no messages are listed too (for the error messages).
    for (const auto& [id, t] : topic_of) {
      if (t >= 0) continue;
      const Channel& c = channels_[id];
      auto s = schemas_.find(c.schema_id);
      topics_.push_back(
          {.name = c.topic,
           .type = s != schemas_.end() ? NormalizeRosType(s->second.name)
                                       : "(no schema)",
           .encoding_name = c.message_encoding,
           .encoding = MessageEncodingFromName(c.message_encoding),
           .message_count = 0});
    }
    return absl::OkStatus();
  }

 private:
  absl::Status Fail(uint64_t offset, absl::string_view reason) const {
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": byte ", offset, ": ", reason));
  }

  // Reads the footer and the summary. Returns true when the summary's chunk
  // indexes were used to list the messages.
  absl::StatusOr<bool> LoadSummary() {
    const uint64_t size = source_->size();
    if (size < 2 * kMcapMagic.size() + kFooterRecord) {
      warnings_.push_back(
          absl::StrCat(path_, ": ", size,
                       " bytes, too short for a footer: the file was cut "
                       "short; playing what it holds"));
      return false;
    }
    const uint64_t footer_at = size - kMcapMagic.size() - kFooterRecord;
    DISCERN_ASSIGN_OR_RETURN(
        std::string tail,
        source_->Read(footer_at, kFooterRecord + kMcapMagic.size()));
    Fields f(tail);
    const uint8_t op = f.U8();
    const uint64_t len = f.U64();
    const uint64_t summary_start = f.U64();
    f.U64();  // summary_offset_start
    const uint32_t summary_crc = f.U32();
    if (op != kOpFooter || len != 20 ||
        std::memcmp(tail.data() + kFooterRecord, kMcapMagic.data(),
                    kMcapMagic.size()) != 0) {
      warnings_.push_back(absl::StrCat(
          path_, ": no footer at the end (", size,
          " bytes): the recording was not closed, probably cut short; playing "
          "it up to the cut"));
      return false;
    }
    data_end_ = footer_at;
    if (summary_start == 0) return false;  // a valid file without a summary
    if (summary_start < kMcapMagic.size() || summary_start > footer_at) {
      warnings_.push_back(absl::StrCat(
          path_, ": the footer's summary_start ", summary_start,
          " is outside the file; scanning the data section instead"));
      return false;
    }
    DISCERN_ASSIGN_OR_RETURN(
        std::string summary,
        source_->Read(summary_start, footer_at - summary_start));
    if (summary_crc != 0) {
      // The CRC covers the summary and the footer up to its CRC field.
      std::string covered = summary + tail.substr(0, kFooterRecord - 4);
      if (Crc32(covered) != summary_crc) {
        warnings_.push_back(absl::StrCat(
            path_,
            ": the summary fails its CRC; scanning the data section instead"));
        return false;
      }
    }
    std::vector<ChunkInfo> chunks;
    Fields records(summary);
    while (records.remaining() > 0) {
      const uint64_t at = summary_start + records.pos();
      const uint8_t rop = records.U8();
      const uint64_t rlen = records.U64();
      std::string_view content = records.Bytes(rlen);
      if (!records.ok()) {
        warnings_.push_back(
            absl::StrCat(path_, ": byte ", at,
                         ": summary record runs past the footer; scanning the "
                         "data section instead"));
        return false;
      }
      if (rop == kOpSchema || rop == kOpChannel) {
        DISCERN_RETURN_IF_ERROR(ParseDefinition(rop, content, at));
      } else if (rop == kOpChunkIndex) {
        Fields c(content);
        c.U64();  // message_start_time
        c.U64();  // message_end_time
        ChunkInfo info;
        info.record_offset = c.U64();
        const uint64_t chunk_length = c.U64();
        const uint64_t map_bytes = c.U32();
        c.Bytes(map_bytes);  // message_index_offsets
        c.U64();             // message_index_length
        c.String();          // compression
        c.U64();             // compressed_size
        c.U64();             // uncompressed_size
        if (!c.ok() || info.record_offset < kMcapMagic.size() ||
            info.record_offset > footer_at ||
            chunk_length > footer_at - info.record_offset) {
          warnings_.push_back(
              absl::StrCat(path_, ": byte ", at,
                           ": a chunk index points outside the data section; "
                           "scanning the data section instead"));
          return false;
        }
        chunks.push_back(info);
      }
    }
    if (chunks.empty())
      return false;  // messages outside chunks: only a scan finds them
    std::sort(chunks.begin(), chunks.end(),
              [](const ChunkInfo& a, const ChunkInfo& b) {
                return a.record_offset < b.record_offset;
              });
    for (const ChunkInfo& c : chunks) {
      DISCERN_ASSIGN_OR_RETURN(std::string prefix,
                               source_->Read(c.record_offset, kRecordPrefix));
      Fields p(prefix);
      const uint8_t rop = p.U8();
      const uint64_t rlen = p.U64();
      if (rop != kOpChunk || rlen > footer_at - c.record_offset - kRecordPrefix)
        return Fail(c.record_offset,
                    "a chunk index points at something that is not a chunk");
      DISCERN_RETURN_IF_ERROR(AddChunk(c.record_offset, rlen));
    }
    return true;
  }

  // Every record from the magic on, up to the footer or the cut.
  absl::Status ScanDataSection() {
    const uint64_t end = data_end_ > 0 ? data_end_ : source_->size();
    uint64_t at = kMcapMagic.size();
    while (at < end) {
      if (end - at < kRecordPrefix) {
        Truncated(at, "a record header");
        break;
      }
      DISCERN_ASSIGN_OR_RETURN(std::string prefix,
                               source_->Read(at, kRecordPrefix));
      Fields p(prefix);
      const uint8_t op = p.U8();
      const uint64_t len = p.U64();
      if (len > end - at - kRecordPrefix) {
        Truncated(at, absl::StrCat("a record of ", len, " bytes (opcode 0x",
                                   absl::Hex(op), ")"));
        break;
      }
      const uint64_t content_at = at + kRecordPrefix;
      if (op == kOpChunk) {
        DISCERN_RETURN_IF_ERROR(AddChunk(at, len));
      } else if (op == kOpSchema || op == kOpChannel || op == kOpMessage) {
        if (len > options_.max_block_bytes)
          return Fail(at, absl::StrCat("a record of ", len,
                                       " bytes, above the limit of ",
                                       options_.max_block_bytes));
        DISCERN_ASSIGN_OR_RETURN(std::string content,
                                 source_->Read(content_at, len));
        if (op == kOpMessage) {
          DISCERN_RETURN_IF_ERROR(
              AddMessage(content, at, /*block=*/-1, content_at));
        } else {
          DISCERN_RETURN_IF_ERROR(ParseDefinition(op, content, at));
        }
      } else if (op == kOpDataEnd || op == kOpFooter) {
        break;  // the summary, if any, follows
      } else if (op == 0x00) {
        return Fail(at, "opcode 0x00 is reserved (not an MCAP record)");
      }
      // Header, message indexes, attachments, metadata: nothing to play.
      at = content_at + len;
    }
    return absl::OkStatus();
  }

  void Truncated(uint64_t at, absl::string_view what) {
    warnings_.push_back(
        absl::StrCat(path_, ": cut short at byte ", at, " of ", source_->size(),
                     " (", what, " runs past the end); playing the ",
                     messages_.size(), " messages before the cut"));
  }

  absl::Status ParseDefinition(uint8_t op, std::string_view content,
                               uint64_t at) {
    Fields f(content);
    const uint16_t id = f.U16();
    if (op == kOpSchema) {
      Schema s;
      s.name = std::string(f.String());
      s.encoding = std::string(f.String());
      f.Bytes(f.U32());  // the schema text
      if (!f.ok()) return Fail(at, "schema record shorter than its fields");
      if (id == 0) return Fail(at, "schema id 0 is reserved");
      schemas_[id] = std::move(s);
    } else {
      Channel c;
      c.schema_id = f.U16();
      c.topic = std::string(f.String());
      c.message_encoding = std::string(f.String());
      f.Bytes(f.U32());  // metadata
      if (!f.ok()) return Fail(at, "channel record shorter than its fields");
      auto it = channels_.find(id);
      if (it != channels_.end() && it->second.topic != c.topic)
        return Fail(at, absl::StrCat("channel ", id, " is defined twice, as ",
                                     it->second.topic, " and ", c.topic));
      channels_[id] = std::move(c);
    }
    return absl::OkStatus();
  }

  // A message record's content at `content_at` (file offset, or offset in the
  // decompressed chunk `block`).
  absl::Status AddMessage(std::string_view content, uint64_t at, int64_t block,
                          uint64_t content_at) {
    Fields f(content);
    const uint16_t channel = f.U16();
    f.U32();  // sequence
    const uint64_t log_time = f.U64();
    f.U64();  // publish_time
    if (!f.ok())
      return Fail(at, "message record shorter than its 22-byte header");
    if (channels_.find(channel) == channels_.end())
      return Fail(at, absl::StrCat("message on channel ", channel,
                                   ", which no channel record defines"));
    if (log_time > static_cast<uint64_t>(INT64_MAX))
      return Fail(at,
                  absl::StrCat("log_time ", log_time, " ns is beyond 2262"));
    RecordingMessage m;
    m.topic = channel;  // the channel id until Load() maps it to a topic
    m.log_time_ns = static_cast<int64_t>(log_time);
    m.block = block;
    m.offset = content_at + f.pos();
    m.size = f.remaining();
    messages_.push_back(m);
    return absl::OkStatus();
  }

  // A chunk record of `len` content bytes at `at`: its header, then its
  // records (decompressed once here to list them; CRC checked).
  absl::Status AddChunk(uint64_t at, uint64_t len) {
    const uint64_t content_at = at + kRecordPrefix;
    constexpr uint64_t kFixed =
        8 + 8 + 8 + 4 + 4;  // up to the compression string's length
    if (len < kFixed) return Fail(at, "chunk record shorter than its header");
    DISCERN_ASSIGN_OR_RETURN(std::string head,
                             source_->Read(content_at, kFixed));
    Fields h(head);
    h.U64();
    h.U64();
    ChunkInfo info;
    info.record_offset = at;
    info.uncompressed_size = h.U64();
    info.uncompressed_crc = h.U32();
    const uint32_t compression_len = h.U32();
    if (compression_len > len - kFixed || len - kFixed - compression_len < 8)
      return Fail(at, "chunk record shorter than its header");
    DISCERN_ASSIGN_OR_RETURN(
        info.compression, source_->Read(content_at + kFixed, compression_len));
    DISCERN_ASSIGN_OR_RETURN(
        std::string records_len_bytes,
        source_->Read(content_at + kFixed + compression_len, 8));
    Fields rl(records_len_bytes);
    info.records_size = rl.U64();
    info.records_offset = content_at + kFixed + compression_len + 8;
    if (info.records_size > len - kFixed - compression_len - 8)
      return Fail(at, absl::StrCat("chunk claims ", info.records_size,
                                   " bytes of records in a record of ", len));
    if (info.compression != "" && info.compression != "zstd" &&
        info.compression != "lz4")
      return Fail(at, absl::StrCat("chunk compression \"", info.compression,
                                   "\" is not supported (none, zstd, lz4)"));
    if (info.uncompressed_size > options_.max_block_bytes)
      return Fail(at, absl::StrCat("chunk of ", info.uncompressed_size,
                                   " bytes uncompressed, above the limit of ",
                                   options_.max_block_bytes));
    const int64_t block = static_cast<int64_t>(chunks_.size());
    chunks_.push_back(info);
    absl::StatusOr<std::string> records = Decompress(info);
    if (records.ok() && info.uncompressed_crc != 0 &&
        Crc32(*records) != info.uncompressed_crc)
      records = absl::DataLossError("its records fail their CRC");
    if (!records.ok()) {
      warnings_.push_back(
          absl::StrCat(path_, ": chunk at byte ", at,
                       " skipped: ", records.status().message()));
      return absl::OkStatus();
    }
    Fields f(*records);
    while (f.remaining() > 0) {
      const uint64_t rat = f.pos();
      const uint8_t op = f.U8();
      const uint64_t rlen = f.U64();
      std::string_view content = f.Bytes(rlen);
      if (!f.ok()) {
        warnings_.push_back(absl::StrCat(
            path_, ": chunk at byte ", at, ": record at offset ", rat,
            " runs past the chunk's end; the rest of the chunk is skipped"));
        break;
      }
      const uint64_t inner_at = rat + kRecordPrefix;
      if (op == kOpMessage) {
        DISCERN_RETURN_IF_ERROR(AddMessage(content, at, block, inner_at));
      } else if (op == kOpSchema || op == kOpChannel) {
        DISCERN_RETURN_IF_ERROR(ParseDefinition(op, content, at));
      }
    }
    return absl::OkStatus();
  }

  uint64_t data_end_ = 0;  // where the footer starts, when there is one
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
};

// ROS 1 bags (format 2.0): "#ROSBAG V2.0\n", then records of a header (uint32
// length, fields "name=value" each with a uint32 length) and data (uint32
// length). Chunks (op 0x05, "none", "bz2" or "lz4") hold connection (0x07)
// and message (0x02) records; the index after the chunks is not needed, so a
// bag cut short (or never reindexed) plays up to the last complete chunk.
class Ros1Recording final : public ChunkedRecording {
 public:
  Ros1Recording(std::unique_ptr<ByteSource> source, std::string path,
                const RecordingOptions& options)
      : ChunkedRecording(std::move(source), std::move(path), options) {}

  std::string format() const override { return "ros1 bag"; }

  absl::Status Load() {
    static constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
    const uint64_t size = source_->size();
    if (size < kMagic.size()) return Fail(0, "too short to be a ROS 1 bag");
    DISCERN_ASSIGN_OR_RETURN(std::string head, source_->Read(0, kMagic.size()));
    if (head != kMagic) {
      return Fail(0,
                  absl::StrCat("not a ROS 1 bag of format 2.0 (starts with \"",
                               absl::CHexEscape(head.substr(0, 12)),
                               "\"; expected #ROSBAG V2.0)"));
    }
    uint64_t at = kMagic.size();
    while (at < size) {
      // Header length, header, data length.
      if (size - at < 4) {
        Truncated(at, "a record header");
        break;
      }
      DISCERN_ASSIGN_OR_RETURN(std::string len_bytes, source_->Read(at, 4));
      const uint64_t header_len = Fields(len_bytes).U32();
      if (header_len > size - at - 4 || size - at - 4 - header_len < 4) {
        Truncated(at,
                  absl::StrCat("a record header of ", header_len, " bytes"));
        break;
      }
      if (header_len > options_.max_block_bytes)
        return Fail(at,
                    absl::StrCat("record header of ", header_len, " bytes"));
      DISCERN_ASSIGN_OR_RETURN(std::string header,
                               source_->Read(at + 4, header_len));
      DISCERN_ASSIGN_OR_RETURN(std::string data_len_bytes,
                               source_->Read(at + 4 + header_len, 4));
      const uint64_t data_len = Fields(data_len_bytes).U32();
      const uint64_t data_at = at + 8 + header_len;
      if (data_len > size - data_at) {
        Truncated(at, absl::StrCat("a record of ", data_len, " bytes"));
        break;
      }
      std::map<std::string, std::string> h;
      DISCERN_RETURN_IF_ERROR(ParseHeader(header, at, &h));
      const std::string op = h["op"];
      if (op == "\x05") {  // chunk
        ChunkInfo info;
        info.record_offset = at;
        info.records_offset = data_at;
        info.records_size = data_len;
        info.compression = h["compression"];
        if (info.compression == "none") info.compression.clear();
        if (h["size"].size() != 4)
          return Fail(at, "chunk without its 4-byte size field");
        info.uncompressed_size = Fields(h["size"]).U32();
        if (info.compression != "" && info.compression != "bz2" &&
            info.compression != "lz4")
          return Fail(at, absl::StrCat("chunk compression \"", info.compression,
                                       "\" is not supported (none, bz2, lz4)"));
        if (info.uncompressed_size > options_.max_block_bytes)
          return Fail(at, absl::StrCat("chunk of ", info.uncompressed_size,
                                       " bytes, above the limit of ",
                                       options_.max_block_bytes));
        const int64_t block = static_cast<int64_t>(chunks_.size());
        chunks_.push_back(info);
        absl::StatusOr<std::string> records = Decompress(info);
        if (!records.ok()) {
          warnings_.push_back(
              absl::StrCat(path_, ": chunk at byte ", at,
                           " skipped: ", records.status().message()));
        } else {
          DISCERN_RETURN_IF_ERROR(ScanRecords(*records, block, at));
        }
      } else if (op == "\x07" || op == "\x02") {  // outside chunks
        if (data_len > options_.max_block_bytes)
          return Fail(at, absl::StrCat("record of ", data_len, " bytes"));
        DISCERN_ASSIGN_OR_RETURN(std::string data,
                                 source_->Read(data_at, data_len));
        DISCERN_RETURN_IF_ERROR(AddRecord(h, data, at, /*block=*/-1, data_at));
      } else if (op.size() != 1) {
        return Fail(at, "record without a one-byte op field");
      }
      at = data_at + data_len;
    }
    // Topics from the connections, in connection order; several connections
    // of one topic (several publishers) are one topic.
    std::map<std::string, int> by_name;
    std::map<uint32_t, int> topic_of;
    for (const auto& [conn, c] : connections_) {
      auto it = by_name.find(c.topic);
      if (it == by_name.end()) {
        it = by_name.emplace(c.topic, static_cast<int>(topics_.size())).first;
        topics_.push_back({.name = c.topic,
                           .type = NormalizeRosType(c.type),
                           .encoding_name = "ros1",
                           .encoding = MessageEncoding::kRos1,
                           .message_count = 0});
      }
      topic_of[conn] = it->second;
    }
    for (RecordingMessage& m : messages_) {
      m.topic = topic_of[static_cast<uint32_t>(m.topic)];
      ++topics_[m.topic].message_count;
    }
    return absl::OkStatus();
  }

 private:
  struct Connection {
    std::string topic, type;
  };

  absl::Status Fail(uint64_t offset, absl::string_view reason) const {
    return absl::InvalidArgumentError(
        absl::StrCat(path_, ": byte ", offset, ": ", reason));
  }
  void Truncated(uint64_t at, absl::string_view what) {
    warnings_.push_back(
        absl::StrCat(path_, ": cut short at byte ", at, " of ", source_->size(),
                     " (", what, " runs past the end); playing the ",
                     messages_.size(), " messages before the cut"));
  }

  // "name=value" fields, each behind a uint32 length.
  absl::Status ParseHeader(std::string_view header, uint64_t at,
                           std::map<std::string, std::string>* out) const {
    Fields f(header);
    while (f.remaining() > 0) {
      std::string_view field = f.String();
      if (!f.ok()) return Fail(at, "record header field runs past the header");
      const size_t eq = field.find('=');
      if (eq == std::string_view::npos)
        return Fail(at, "record header field without '='");
      (*out)[std::string(field.substr(0, eq))] =
          std::string(field.substr(eq + 1));
    }
    return absl::OkStatus();
  }

  absl::Status ScanRecords(std::string_view records, int64_t block,
                           uint64_t chunk_at) {
    Fields f(records);
    while (f.remaining() > 0) {
      const uint64_t rat = f.pos();
      std::string_view header = f.String();
      std::string_view data = f.String();
      if (!f.ok()) {
        warnings_.push_back(absl::StrCat(
            path_, ": chunk at byte ", chunk_at, ": record at offset ", rat,
            " runs past the chunk's end; the rest of the chunk is skipped"));
        break;
      }
      std::map<std::string, std::string> h;
      DISCERN_RETURN_IF_ERROR(ParseHeader(header, chunk_at, &h));
      const uint64_t data_offset =
          static_cast<uint64_t>(data.data() - records.data());
      DISCERN_RETURN_IF_ERROR(AddRecord(h, data, chunk_at, block, data_offset));
    }
    return absl::OkStatus();
  }

  absl::Status AddRecord(std::map<std::string, std::string>& h,
                         std::string_view data, uint64_t at, int64_t block,
                         uint64_t data_offset) {
    const std::string& op = h["op"];
    if (h["conn"].size() != 4)
      return absl::OkStatus();  // index records and the like
    const uint32_t conn = Fields(h["conn"]).U32();
    if (op == "\x07") {
      // The data is the connection header: topic, type, md5sum, ...
      std::map<std::string, std::string> ch;
      DISCERN_RETURN_IF_ERROR(ParseHeader(data, at, &ch));
      Connection c{.topic = h["topic"], .type = ch["type"]};
      if (c.topic.empty()) c.topic = ch["topic"];
      connections_[conn] = std::move(c);
    } else if (op == "\x02") {
      if (connections_.find(conn) == connections_.end())
        return Fail(at, absl::StrCat("message on connection ", conn,
                                     ", which no connection record defines"));
      if (h["time"].size() != 8)
        return Fail(at, "message without its 8-byte time field");
      Fields t(h["time"]);
      const uint64_t sec = t.U32(), nsec = t.U32();
      RecordingMessage m;
      m.topic = static_cast<int>(conn);  // the connection until Load() maps it
      m.log_time_ns = static_cast<int64_t>(sec * 1000000000 + nsec);
      m.block = block;
      m.offset = data_offset;
      m.size = data.size();
      messages_.push_back(m);
    }
    return absl::OkStatus();
  }

  std::map<uint32_t, Connection> connections_;
};

absl::StatusOr<std::unique_ptr<Recording>> OpenMcap(
    std::unique_ptr<ByteSource> source, const std::string& name,
    const RecordingOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  auto recording =
      std::make_unique<McapRecording>(std::move(source), name, options);
  DISCERN_RETURN_IF_ERROR(recording->Load());
  return std::unique_ptr<Recording>(std::move(recording));
}

}  // namespace

absl::StatusOr<std::unique_ptr<Recording>> OpenMcapFile(
    const std::string& path, const RecordingOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<FileSource> file,
                           FileSource::Open(path));
  return OpenMcap(std::move(file), path, options);
}

absl::StatusOr<std::unique_ptr<Recording>> OpenMcapBytes(
    std::string bytes, const std::string& name,
    const RecordingOptions& options) {
  return OpenMcap(std::make_unique<MemorySource>(std::move(bytes)), name,
                  options);
}

absl::StatusOr<std::unique_ptr<Recording>> OpenRos1Bag(
    const std::string& path, const RecordingOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<FileSource> file,
                           FileSource::Open(path));
  auto recording =
      std::make_unique<Ros1Recording>(std::move(file), path, options);
  DISCERN_RETURN_IF_ERROR(recording->Load());
  return std::unique_ptr<Recording>(std::move(recording));
}

absl::StatusOr<std::unique_ptr<Recording>> OpenRos1BagBytes(
    std::string bytes, const std::string& name,
    const RecordingOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  auto recording = std::make_unique<Ros1Recording>(
      std::make_unique<MemorySource>(std::move(bytes)), name, options);
  DISCERN_RETURN_IF_ERROR(recording->Load());
  return std::unique_ptr<Recording>(std::move(recording));
}

}  // namespace discern::io
