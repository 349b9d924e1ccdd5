// File: core/io/internal/bag_scanner.h
//
// The robot-recording layouts of SequenceReader (kMcap, kRosbag2Sqlite):
// topic choice, pairing and calibration (bag_sequence.cc).

#ifndef DISCERN_CORE_IO_INTERNAL_BAG_SCANNER_H_
#define DISCERN_CORE_IO_INTERNAL_BAG_SCANNER_H_

#include <filesystem>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/io/sequence.h"

namespace discern::io {

struct BagScanner {
  // A rosbag2 folder (with metadata.yaml): its storage.
  static absl::StatusOr<SequenceLayout> DetectFolder(
      const std::filesystem::path& dir);
  // Opens the recording at `path` (a file, or a rosbag2 folder) and fills
  // `reader`'s entries, intrinsics, depth units, warnings and notes.
  static absl::Status Scan(const std::filesystem::path& path,
                           SequenceLayout layout,
                           const SequenceReaderOptions& options,
                           SequenceReader* reader);

 private:
  class Scanner;  // shares the friendship with SequenceReader
};

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_INTERNAL_BAG_SCANNER_H_
