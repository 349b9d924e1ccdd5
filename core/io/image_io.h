// File: core/io/image_io.h
//
// Colour and depth images from files or in-memory bytes (PNG, JPEG, TIFF,
// PPM/PGM), and PNG encoding. Conventions: colour comes back as CV_8UC3 in RGB
// byte order (the project's order, not OpenCV's BGR), depth as CV_32FC1 in
// metres with 0 = no reading. A 16-bit depth value v becomes v /
// units_per_metre metres (TUM RGB-D: 5000 per metre; Kinect millimetres: 1000).
//
//   DISCERN_ASSIGN_OR_RETURN(cv::Mat rgb, ReadColorImage("rgb/1.png"));
//   DISCERN_ASSIGN_OR_RETURN(cv::Mat depth_m, ReadDepthImage("depth/1.png",
//   5000.0)); DISCERN_ASSIGN_OR_RETURN(std::string png, EncodePng(rgb));

#ifndef DISCERN_CORE_IO_IMAGE_IO_H_
#define DISCERN_CORE_IO_IMAGE_IO_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "opencv2/core.hpp"

namespace discern::io {

// The depth scales of the common formats, in file units per metre.
inline constexpr double kTumDepthUnitsPerMetre = 5000.0;
inline constexpr double kMillimetreDepthUnitsPerMetre = 1000.0;

// The most pixels an image may decode to (4096 x 4096, or any other shape of
// that area with sides up to 16384): checked from the header, before the
// decoder allocates anything, so that a small file claiming a huge image (a
// decompression bomb) costs nothing.
inline constexpr int64_t kMaxDecodedPixels = int64_t{4096} * 4096;

struct ColorImageOptions {
  // false: grey files are expanded to CV_8UC3 RGB. true: grey files stay
  // CV_8UC1 (colour files are still CV_8UC3 RGB).
  bool keep_gray = false;
  // Width x height the header may claim. 1..kMaxDecodedPixels.
  int64_t max_pixels = kMaxDecodedPixels;
};

enum class ImageFormat { kPng, kJpeg, kTiff, kPnm, kBmp };

// What an image's header says, read without decoding anything.
struct ImageHeader {
  ImageFormat format = ImageFormat::kPng;
  int width = 0;   // pixels, 1..16384
  int height = 0;  // pixels, 1..16384
  // Samples per pixel as stored: 1 grey, 2 grey + alpha, 3 colour (palette
  // images included), 4 colour + alpha (or CMYK JPEG).
  int channels = 0;
  int bits_per_sample = 0;  // 1..16; 32 for float TIFF
};

// "PNG", "JPEG", "TIFF", "PNM", "BMP".
const char* FormatName(ImageFormat format);

// The header of PNG, JPEG, TIFF, PNM (PGM/PPM) or BMP bytes, after the
// structural checks that catch cut streams (PNG chunks up to IEND, JPEG's
// end-of-image marker). Errors (kInvalidArgument): empty, truncated or corrupt
// bytes, another format, sides outside 1..16384.
absl::StatusOr<ImageHeader> ReadImageHeader(std::string_view bytes);

// Reads a colour image: CV_8UC3 RGB (or CV_8UC1 for grey files with keep_gray).
// An alpha channel is dropped; 16-bit colour is reduced to 8 bits (v / 257).
// Errors: kNotFound for a missing file, kInvalidArgument (with the path) for
// truncated, corrupt or unsupported files.
absl::StatusOr<cv::Mat> ReadColorImage(const std::string& path,
                                       const ColorImageOptions& options = {});

// Reads a single-channel depth image: 16-bit PNG, PGM (16-bit big-endian,
// maxval > 255) or TIFF (16-bit, or 32-bit float in file units) -> CV_32FC1
// metres, 0 = no reading (NaN in a float file also becomes 0). Errors
// (kInvalidArgument): units_per_metre <= 0 or not finite, 8-bit files (a depth
// map needs 16 bits), more than one channel, negative or infinite float values,
// truncated or corrupt files.
absl::StatusOr<cv::Mat> ReadDepthImage(const std::string& path,
                                       double units_per_metre);

// The same from encoded bytes in memory (PNG, JPEG, TIFF, PPM/PGM, BMP), as
// received by the server. The header is read first (ReadImageHeader): images
// over `max_pixels`, and for depth images more than one channel or 8-bit
// samples, are refused before anything is decoded. Truncated PNG (no IEND
// chunk) and JPEG (no end-of-image marker) bytes are rejected before decoding,
// and JPEG data that libjpeg finds corrupt or short (which it would otherwise
// fill with grey) is an error too, so a cut stream never decodes to a partly
// grey image.
absl::StatusOr<cv::Mat> DecodeColorImage(std::string_view bytes,
                                         const ColorImageOptions& options = {});
absl::StatusOr<cv::Mat> DecodeDepthImage(
    std::string_view bytes, double units_per_metre,
    int64_t max_pixels = kMaxDecodedPixels);

// PNG bytes of `image`: CV_8UC1, CV_8UC3 (taken as RGB), CV_8UC4 (RGBA),
// CV_16UC1 or CV_16UC3 (RGB). DecodeColorImage(EncodePng(rgb)) == rgb, bit for
// bit.
absl::StatusOr<std::string> EncodePng(const cv::Mat& image);

// 16-bit PNG bytes of a CV_32FC1 depth image in metres: round(z *
// units_per_metre); 0 / NaN -> 0. Errors for negative or infinite depths and
// for depths beyond 65535 units (13.1 m at the TUM scale).
absl::StatusOr<std::string> EncodeDepthPng(const cv::Mat& depth_m,
                                           double units_per_metre);

// Writers: the encoded bytes to `path` (the folder must exist).
absl::Status WritePng(const std::string& path, const cv::Mat& image);
absl::Status WriteDepthPng(const std::string& path, const cv::Mat& depth_m,
                           double units_per_metre);

// Whole-file helpers shared by the readers: kNotFound for a missing file,
// kInvalidArgument otherwise.
absl::StatusOr<std::string> ReadFileBytes(const std::string& path);
absl::Status WriteFileBytes(const std::string& path, std::string_view bytes);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_IMAGE_IO_H_
