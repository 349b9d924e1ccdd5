// File: core/io/internal/mcap_format.h
//
// The constants of the MCAP format shared by its reader (recording.cc) and
// writer (mcap_writer.cc), and the CRC-32 it uses (zlib's, the IEEE 802.3
// polynomial).

#ifndef DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_
#define DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_

#include <algorithm>
#include <array>
#include <cstdint>
#include <string_view>

#include "zlib.h"

namespace discern::io::mcap {

inline constexpr std::array<uint8_t, 8> kMagic = {0x89, 'M',  'C',  'A',
                                                  'P',  0x30, '\r', '\n'};
inline constexpr uint8_t kOpHeader = 0x01, kOpFooter = 0x02, kOpSchema = 0x03,
                         kOpChannel = 0x04, kOpMessage = 0x05, kOpChunk = 0x06,
                         kOpMessageIndex = 0x07, kOpChunkIndex = 0x08,
                         kOpStatistics = 0x0B, kOpDataEnd = 0x0F;
inline constexpr uint64_t kRecordPrefix = 9;  // opcode + uint64 length
inline constexpr uint64_t kFooterRecord = kRecordPrefix + 20;

// CRC-32 of `data`, continuing from `crc` (0 to start): zlib's.
inline uint32_t Crc32(std::string_view data, uint32_t crc = 0) {
  // zlib takes lengths as uInt: feed it in pieces.
  uLong c = crc;
  while (!data.empty()) {
    const size_t n = std::min<size_t>(data.size(), 1u << 30);
    c = crc32(c, reinterpret_cast<const Bytef*>(data.data()),
              static_cast<uInt>(n));
    data.remove_prefix(n);
  }
  return static_cast<uint32_t>(c);
}

}  // namespace discern::io::mcap

#endif  // DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_
