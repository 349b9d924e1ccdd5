// File: core/io/internal/mcap_format.h
//
// The constants of the MCAP format shared by its reader (recording.cc) and
// writer (mcap_writer.cc), and the CRC-32 it uses (the zlib / IEEE 802.3
// polynomial, reflected).

#ifndef DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_
#define DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_

#include <array>
#include <cstdint>
#include <string_view>

namespace discern::io::mcap {

inline constexpr std::array<uint8_t, 8> kMagic = {0x89, 'M',  'C',  'A',
                                                  'P',  0x30, '\r', '\n'};
inline constexpr uint8_t kOpHeader = 0x01, kOpFooter = 0x02, kOpSchema = 0x03,
                         kOpChannel = 0x04, kOpMessage = 0x05, kOpChunk = 0x06,
                         kOpMessageIndex = 0x07, kOpChunkIndex = 0x08,
                         kOpStatistics = 0x0B, kOpDataEnd = 0x0F;
inline constexpr uint64_t kRecordPrefix = 9;  // opcode + uint64 length
inline constexpr uint64_t kFooterRecord = kRecordPrefix + 20;

// CRC-32 of `data`, continuing from `crc` (0 to start).
inline uint32_t Crc32(std::string_view data, uint32_t crc = 0) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = crc ^ 0xFFFFFFFFu;
  for (unsigned char b : data) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

}  // namespace discern::io::mcap

#endif  // DISCERN_CORE_IO_INTERNAL_MCAP_FORMAT_H_
