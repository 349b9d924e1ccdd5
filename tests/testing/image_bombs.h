// Decompression bombs for tests: small, valid image files that claim (and
// really decode to) a huge image. Built by hand so that no test has to hold
// the huge image in memory to encode it.
//
//   const std::string png = testing::PngBomb(16384, 16384);  // about 210 KB
//   // decodes to 16384 x 16384 grey pixels of 0 (268 MB as 8-bit)

#ifndef DISCERN_TESTS_TESTING_IMAGE_BOMBS_H_
#define DISCERN_TESTS_TESTING_IMAGE_BOMBS_H_

#include <cstdint>
#include <string>

namespace discern::testing {

namespace image_bombs_internal {

inline uint32_t Crc32(const std::string& bytes) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : bytes) {
    crc ^= c;
    for (int k = 0; k < 8; ++k)
      crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

inline void PutBigEndian32(uint32_t v, std::string* out) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out->push_back(static_cast<char>((v >> shift) & 0xFF));
}

inline void PutChunk(const std::string& type, const std::string& data,
                     std::string* png) {
  PutBigEndian32(static_cast<uint32_t>(data.size()), png);
  const std::string body = type + data;
  png->append(body);
  PutBigEndian32(Crc32(body), png);
}

// Deflate bits, least significant first; Huffman codes go in from their most
// significant bit (RFC 1951, 3.1.1).
class BitWriter {
 public:
  void Bits(uint32_t value, int count) {  // plain values, LSB first
    for (int i = 0; i < count; ++i) Bit((value >> i) & 1u);
  }
  void Code(uint32_t code, int length) {  // Huffman codes, MSB first
    for (int i = length - 1; i >= 0; --i) Bit((code >> i) & 1u);
  }
  std::string Finish() {
    if (used_ > 0) out_.push_back(static_cast<char>(current_));
    return out_;
  }

 private:
  void Bit(uint32_t b) {
    current_ |= b << used_;
    if (++used_ == 8) {
      out_.push_back(static_cast<char>(current_));
      current_ = 0;
      used_ = 0;
    }
  }
  std::string out_;
  uint32_t current_ = 0;
  int used_ = 0;
};

// A zlib stream of `n` zero bytes (n >= 1): one fixed-Huffman block holding a
// literal 0 and then copies of distance 1.
inline std::string ZlibZeros(uint64_t n) {
  BitWriter w;
  w.Bits(1, 1);     // BFINAL
  w.Bits(1, 2);     // BTYPE = fixed Huffman
  w.Code(0x30, 8);  // literal 0
  uint64_t left = n - 1;
  while (left > 0) {
    // Lengths 3..258; the length of the last copy must be at least 3, so a
    // short tail is written as literals.
    if (left < 3) {
      w.Code(0x30, 8);
      --left;
      continue;
    }
    const uint64_t len = left > 258 ? 258 : left;
    if (len == 258) {
      w.Code(0xC5, 8);  // symbol 285: length 258, no extra bits
    } else {
      // Symbols 257..284 with their extra bits (RFC 1951, 3.2.5).
      static const int kBase[] = {3,  4,  5,  6,   7,   8,   9,   10, 11, 13,
                                  15, 17, 19, 23,  27,  31,  35,  43, 51, 59,
                                  67, 83, 99, 115, 131, 163, 195, 227};
      static const int kExtra[] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2,
                                   2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5};
      int k = 27;
      while (kBase[k] > static_cast<int>(len)) --k;
      const int symbol = 257 + k;
      if (symbol <= 279) {
        w.Code(static_cast<uint32_t>(symbol - 256), 7);
      } else {
        w.Code(static_cast<uint32_t>(0xC0 + symbol - 280), 8);
      }
      w.Bits(static_cast<uint32_t>(len - kBase[k]), kExtra[k]);
    }
    w.Code(0, 5);  // distance code 0: distance 1
    left -= len;
  }
  w.Code(0, 7);  // end of block (symbol 256)
  std::string z("\x78\x01", 2);
  z += w.Finish();
  // Adler-32 of n zeros: a = 1, b = n (mod 65521).
  PutBigEndian32(static_cast<uint32_t>(((n % 65521) << 16) | 1u), &z);
  return z;
}

}  // namespace image_bombs_internal

// A valid 1-bit grey PNG of width x height black pixels, a few hundred KB at
// 16384 x 16384.
inline std::string PngBomb(uint32_t width, uint32_t height) {
  using namespace image_bombs_internal;
  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  PutBigEndian32(width, &ihdr);
  PutBigEndian32(height, &ihdr);
  ihdr += std::string("\x01\x00\x00\x00\x00", 5);  // 1 bit, grey, no interlace
  PutChunk("IHDR", ihdr, &png);
  const uint64_t row = 1 + (uint64_t{width} + 7) / 8;  // filter byte + bits
  PutChunk("IDAT", ZlibZeros(row * height), &png);
  PutChunk("IEND", "", &png);
  return png;
}

}  // namespace discern::testing

#endif  // DISCERN_TESTS_TESTING_IMAGE_BOMBS_H_
