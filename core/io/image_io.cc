// File: core/io/image_io.cc

#include "core/io/image_io.h"

#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

// jpeglib.h needs FILE and size_t declared first.
#include <jerror.h>
#include <jpeglib.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "core/common/status_macros.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace discern::io {
namespace {

absl::Status WithPath(const absl::Status& s, const std::string& path) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(path, ": ", s.message()));
}

constexpr unsigned char kPngSignature[8] = {0x89, 'P',  'N',  'G',
                                            '\r', '\n', 0x1a, '\n'};

// The largest image side accepted from bytes, as for intrinsics (a hostile
// header must not make the decoder allocate gigabytes).
constexpr int64_t kMaxImageSide = 16384;

absl::Status CheckSize(absl::string_view format, int64_t width,
                       int64_t height) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide ||
      height > kMaxImageSide) {
    return absl::InvalidArgumentError(absl::StrCat(
        format, " header says ", width, "x", height, ": sides must be 1..",
        kMaxImageSide, " (corrupt header?)"));
  }
  return absl::OkStatus();
}

uint32_t BigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
         (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

uint32_t LittleEndian32(const unsigned char* p) {
  return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) |
         (uint32_t{p[3]} << 24);
}

// A header whose size passed CheckSize.
absl::StatusOr<ImageHeader> Header(ImageFormat format, int64_t width,
                                   int64_t height, int channels, int bits) {
  DISCERN_RETURN_IF_ERROR(CheckSize(FormatName(format), width, height));
  ImageHeader h;
  h.format = format;
  h.width = static_cast<int>(width);
  h.height = static_cast<int>(height);
  h.channels = channels;
  h.bits_per_sample = bits;
  return h;
}

// The image size in a JPEG's start-of-frame segment, or an error.
absl::StatusOr<ImageHeader> JpegHeader(absl::string_view bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t pos = 2;
  while (pos + 4 <= bytes.size()) {
    if (b[pos] != 0xFF)
      return absl::InvalidArgumentError("corrupt JPEG: bad marker");
    const unsigned char marker = b[pos + 1];
    if (marker == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) ||
        marker == 0x01) {
      pos += 2;
      continue;
    }
    const size_t length = (size_t{b[pos + 2]} << 8) | b[pos + 3];
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 &&
                     marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (pos + 10 > bytes.size())
        return absl::InvalidArgumentError("truncated JPEG header");
      const int64_t height = (int64_t{b[pos + 5]} << 8) | b[pos + 6];
      const int64_t width = (int64_t{b[pos + 7]} << 8) | b[pos + 8];
      return Header(ImageFormat::kJpeg, width, height, b[pos + 9], b[pos + 4]);
    }
    if (marker == 0xDA || length < 2)
      break;  // scan data before any frame header
    pos += 2 + length;
  }
  return absl::InvalidArgumentError(
      "corrupt JPEG: no frame header (SOF) before the image data");
}

// The size and sample range in a binary or text PNM header (P2, P3, P5, P6).
absl::StatusOr<ImageHeader> PnmHeader(absl::string_view bytes) {
  size_t pos = 2;
  int64_t values[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    while (pos < bytes.size()) {
      if (bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
      } else if (absl::ascii_isspace(static_cast<unsigned char>(bytes[pos]))) {
        ++pos;
      } else {
        break;
      }
    }
    int digits = 0;
    while (pos < bytes.size() &&
           absl::ascii_isdigit(static_cast<unsigned char>(bytes[pos])) &&
           digits < 12) {
      values[k] = values[k] * 10 + (bytes[pos++] - '0');
      ++digits;
    }
    if (digits == 0) {
      return absl::InvalidArgumentError(
          k < 2 ? "corrupt PNM header: no image size"
                : "corrupt PNM header: no maxval");
    }
  }
  const bool colour = bytes[1] == '3' || bytes[1] == '6';
  return Header(ImageFormat::kPnm, values[0], values[1], colour ? 3 : 1,
                values[2] > 255 ? 16 : 8);
}

// The size, samples per pixel and bits per sample in the first IFD of a TIFF
// (little- or big-endian).
absl::StatusOr<ImageHeader> TiffHeader(absl::string_view bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const bool little = b[0] == 'I';
  auto u16 = [&](size_t at) -> uint32_t {
    return little ? (uint32_t{b[at]} | (uint32_t{b[at + 1]} << 8))
                  : ((uint32_t{b[at]} << 8) | uint32_t{b[at + 1]});
  };
  auto u32 = [&](size_t at) -> uint32_t {
    return little ? (u16(at) | (u16(at + 2) << 16))
                  : ((u16(at) << 16) | u16(at + 2));
  };
  if (bytes.size() < 8)
    return absl::InvalidArgumentError("truncated TIFF header");
  const size_t ifd = u32(4);
  if (ifd + 2 > bytes.size())
    return absl::InvalidArgumentError("truncated TIFF: no image directory");
  const size_t entries = u16(ifd);
  int64_t width = -1, height = -1, bits = 1, samples = 1;
  for (size_t k = 0; k < entries; ++k) {
    const size_t e = ifd + 2 + 12 * k;
    if (e + 12 > bytes.size())
      return absl::InvalidArgumentError("truncated TIFF image directory");
    const uint32_t tag = u16(e), type = u16(e + 2), count = u32(e + 4);
    const int64_t value = type == 3 ? u16(e + 8) : u32(e + 8);
    switch (tag) {
      case 256:
        width = value;
        break;
      case 257:
        height = value;
        break;
      case 258:  // BitsPerSample: one SHORT per sample; up to two fit inline
        if (type == 3 && count > 2) {
          const size_t at = u32(e + 8);
          if (at + 2 > bytes.size())
            return absl::InvalidArgumentError("truncated TIFF image directory");
          bits = u16(at);
        } else {
          bits = value;
        }
        break;
      case 277:  // SamplesPerPixel
        samples = value;
        break;
      default:
        break;
    }
  }
  if (samples < 1 || samples > 4 || bits < 1 || bits > 64) {
    return absl::InvalidArgumentError(absl::StrCat(
        "TIFF header says ", samples, " samples of ", bits,
        " bits per pixel: 1 to 4 samples of up to 32 bits are supported"));
  }
  return Header(ImageFormat::kTiff, width, height, static_cast<int>(samples),
                static_cast<int>(bits));
}

// The size in a BMP's info header (BITMAPCOREHEADER or a later one; a negative
// height means top-down rows).
absl::StatusOr<ImageHeader> BmpHeader(absl::string_view bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 26)
    return absl::InvalidArgumentError("truncated BMP header");
  const uint32_t info = LittleEndian32(b + 14);
  int64_t width = 0, height = 0, bpp = 0;
  if (info == 12) {
    width = b[18] | (b[19] << 8);
    height = b[20] | (b[21] << 8);
    bpp = b[24] | (b[25] << 8);
  } else {
    if (bytes.size() < 30)
      return absl::InvalidArgumentError("truncated BMP header");
    width = static_cast<int32_t>(LittleEndian32(b + 18));
    height = static_cast<int32_t>(LittleEndian32(b + 22));
    if (height < 0) height = -height;
    bpp = b[28] | (b[29] << 8);
  }
  return Header(ImageFormat::kBmp, width, height, bpp == 32 ? 4 : 3, 8);
}

// Structural checks that catch cut streams before a decoder can half-decode
// them, and the header.
absl::StatusOr<ImageHeader> ParseHeader(absl::string_view bytes) {
  if (bytes.empty()) return absl::InvalidArgumentError("image bytes are empty");
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 8 && std::memcmp(b, kPngSignature, bytes.size()) == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("truncated PNG: ", bytes.size(),
                     " bytes, not even the 8-byte signature"));
  }
  if (bytes.size() >= 8 && std::memcmp(b, kPngSignature, 8) == 0) {
    // Walk the chunks: each is length (4, big-endian), type (4), data, CRC (4);
    // the last must be IEND.
    absl::StatusOr<ImageHeader> header;
    size_t pos = 8;
    while (true) {
      if (pos + 12 > bytes.size()) {
        return absl::InvalidArgumentError(
            absl::StrCat("truncated PNG: stream ends at byte ", bytes.size(),
                         " inside a chunk header"));
      }
      const uint32_t length = BigEndian32(b + pos);
      if (length > bytes.size() || pos + 12 + length > bytes.size()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "truncated PNG: chunk '", bytes.substr(pos + 4, 4), "' of ", length,
            " bytes runs past the end (", bytes.size(), " bytes)"));
      }
      if (pos == 8) {
        if (bytes.substr(pos + 4, 4) != "IHDR" || length < 13) {
          return absl::InvalidArgumentError(
              "corrupt PNG: the first chunk is not IHDR");
        }
        // IHDR: width, height, bit depth, colour type (0 grey, 2 RGB,
        // 3 palette, 4 grey + alpha, 6 RGBA).
        const unsigned char colour_type = b[pos + 17];
        const int channels = colour_type == 0   ? 1
                             : colour_type == 4 ? 2
                             : colour_type == 6 ? 4
                                                : 3;
        header = Header(ImageFormat::kPng, BigEndian32(b + pos + 8),
                        BigEndian32(b + pos + 12), channels, b[pos + 16]);
        if (!header.ok()) return header.status();
      }
      if (bytes.substr(pos + 4, 4) == "IEND") return header;
      pos += 12 + length;
    }
  }
  if (bytes.size() >= 2 && b[0] == 0xFF && b[1] == 0xD8) {
    // JPEG: the stream must end with the EOI marker (trailing zero padding is
    // tolerated).
    size_t end = bytes.size();
    while (end > 2 && b[end - 1] == 0) --end;
    if (end < 4 || b[end - 2] != 0xFF || b[end - 1] != 0xD9) {
      return absl::InvalidArgumentError(
          "truncated JPEG: no end-of-image marker (FFD9)");
    }
    return JpegHeader(bytes);
  }
  if (bytes.size() >= 2 && b[0] == 'P' &&
      std::strchr("2356", b[1]) != nullptr && b[1] != '\0') {
    return PnmHeader(bytes);
  }
  if (bytes.size() >= 4 &&
      ((b[0] == 'I' && b[1] == 'I' && b[2] == 42 && b[3] == 0) ||
       (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == 42))) {
    return TiffHeader(bytes);
  }
  if (bytes.size() >= 2 && b[0] == 'B' && b[1] == 'M') return BmpHeader(bytes);
  // Anything else is refused before OpenCV sees it: cv::imdecode would try
  // every codec it was built with (GDCM's DICOM reader among them), and a
  // 201-byte stream tagged DICM makes that one allocate and clear 4 GB
  // (tests/fuzz/regressions/image/timeout-dicom-4gb-value-length).
  return absl::InvalidArgumentError(
      "unsupported image encoding: expected PNG, JPEG, TIFF, PNM (PGM/PPM) or "
      "BMP bytes");
}

absl::Status CheckPixels(const ImageHeader& h, int64_t max_pixels) {
  const int64_t pixels = int64_t{h.width} * h.height;
  if (pixels > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat(
        FormatName(h.format), " header says ", h.width, "x", h.height, " = ",
        pixels, " pixels, more than the ", max_pixels,
        " an image may decode to (refused before decoding)"));
  }
  return absl::OkStatus();
}

// libjpeg's error manager: errors, and warnings about corrupt or missing data
// (which libjpeg would otherwise repair by filling grey), jump back to RunJpeg
// with the message. Warnings about metadata only (an unknown JFIF revision or
// Adobe transform code, a bad ICC profile) do not stop the decoding.
struct JpegErrors {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {0};
};

[[noreturn]] void JpegFail(j_common_ptr cinfo) {
  auto* errors = reinterpret_cast<JpegErrors*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, errors->message);
  std::longjmp(errors->jump, 1);
}

void JpegMessage(j_common_ptr cinfo, int level) {
  if (level >= 0) return;  // trace messages
  const int code = cinfo->err->msg_code;
  if (code == JWRN_JFIF_MAJOR || code == JWRN_ADOBE_XFORM ||
      code == JWRN_BOGUS_ICC) {
    return;
  }
  JpegFail(cinfo);
}

// Decodes into *image (grey or BGR) or, for 4 components, *cmyk. The Mats
// belong to the caller, so that nothing this function's frame holds is needed
// after a longjmp; what libjpeg allocated is freed on every path.
absl::Status RunJpeg(std::string_view bytes, const ImageHeader& header,
                     cv::Mat* image, cv::Mat* cmyk) {
  jpeg_decompress_struct cinfo;
  JpegErrors errors;
  cinfo.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = JpegFail;
  errors.manager.emit_message = JpegMessage;
  jpeg_create_decompress(&cinfo);
  if (setjmp(errors.jump) != 0) {
    jpeg_destroy_decompress(&cinfo);
    return absl::InvalidArgumentError(
        absl::StrCat("corrupt JPEG: ", errors.message));
  }
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  if (jpeg_read_header(&cinfo, TRUE) != JPEG_HEADER_OK ||
      static_cast<int>(cinfo.image_width) != header.width ||
      static_cast<int>(cinfo.image_height) != header.height ||
      cinfo.num_components != header.channels) {
    jpeg_destroy_decompress(&cinfo);
    return absl::InvalidArgumentError(
        "corrupt JPEG: the frame header libjpeg reads is not the first one");
  }
  cinfo.out_color_space = header.channels == 1   ? JCS_GRAYSCALE
                          : header.channels == 4 ? JCS_CMYK
                                                 : JCS_EXT_BGR;
  cv::Mat* target = header.channels == 4 ? cmyk : image;
  target->create(header.height, header.width, CV_8UC(header.channels));
  jpeg_start_decompress(&cinfo);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row =
        target->ptr<unsigned char>(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return absl::OkStatus();
}

// JPEG bytes -> CV_8UC1 grey or CV_8UC3 BGR (cv::imdecode's layout), decoded
// with libjpeg directly so that its warnings about corrupt data are errors.
absl::StatusOr<cv::Mat> DecodeJpeg(std::string_view bytes,
                                   const ImageHeader& header) {
  if (header.channels != 1 && header.channels != 3 && header.channels != 4) {
    return absl::InvalidArgumentError(absl::StrCat(
        "JPEG with ", header.channels,
        " components: 1 (grey), 3 (colour) or 4 (CMYK) are supported"));
  }
  cv::Mat image, cmyk;
  DISCERN_RETURN_IF_ERROR(RunJpeg(bytes, header, &image, &cmyk));
  if (header.channels == 4) {
    // Adobe's inverted CMYK, converted as OpenCV's JPEG reader does.
    image.create(header.height, header.width, CV_8UC3);
    for (int y = 0; y < image.rows; ++y) {
      const unsigned char* in = cmyk.ptr<unsigned char>(y);
      cv::Vec3b* out = image.ptr<cv::Vec3b>(y);
      for (int x = 0; x < image.cols; ++x, in += 4) {
        const int k = in[3];
        out[x] = cv::Vec3b(static_cast<uchar>(k - ((255 - in[2]) * k >> 8)),
                           static_cast<uchar>(k - ((255 - in[1]) * k >> 8)),
                           static_cast<uchar>(k - ((255 - in[0]) * k >> 8)));
      }
    }
  }
  return image;
}

absl::StatusOr<cv::Mat> Decode(std::string_view bytes,
                               const ImageHeader& header) {
  if (header.format == ImageFormat::kJpeg) return DecodeJpeg(bytes, header);
  cv::Mat image;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    image = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("corrupt image: OpenCV: ", e.what()));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("corrupt image: ", e.what()));
  }
  if (image.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("corrupt or unsupported image (", bytes.size(),
                     " bytes): no decoder accepted it"));
  }
  return image;
}

absl::Status CheckScale(double units_per_metre) {
  if (!std::isfinite(units_per_metre) || units_per_metre <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "units_per_metre: must be finite and > 0, got ", units_per_metre));
  }
  return absl::OkStatus();
}

absl::StatusOr<cv::Mat> ToColor(cv::Mat image,
                                const ColorImageOptions& options) {
  if (image.depth() == CV_16U) {
    cv::Mat eight;
    image.convertTo(eight, CV_8U, 1.0 / 257.0);
    image = eight;
  } else if (image.depth() != CV_8U) {
    return absl::InvalidArgumentError(absl::StrCat(
        "colour image must be 8 or 16 bits per channel, got OpenCV depth ",
        image.depth()));
  }
  cv::Mat out;
  switch (image.channels()) {
    case 1:
      if (options.keep_gray) return image;
      cv::cvtColor(image, out, cv::COLOR_GRAY2RGB);
      return out;
    case 3:
      cv::cvtColor(image, out, cv::COLOR_BGR2RGB);
      return out;
    case 4:
      cv::cvtColor(image, out, cv::COLOR_BGRA2RGB);
      return out;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "colour image must have 1, 3 or 4 channels, got ", image.channels()));
  }
}

absl::StatusOr<cv::Mat> ToDepth(const cv::Mat& image, double units_per_metre) {
  if (image.channels() != 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "depth image must have 1 channel, got ", image.channels()));
  }
  const double scale = 1.0 / units_per_metre;
  cv::Mat depth(image.rows, image.cols, CV_32FC1);
  switch (image.depth()) {
    case CV_16U:
      image.convertTo(depth, CV_32F, scale);
      return depth;
    case CV_32F:
      for (int y = 0; y < image.rows; ++y) {
        const float* in = image.ptr<float>(y);
        float* out = depth.ptr<float>(y);
        for (int x = 0; x < image.cols; ++x) {
          const float v = in[x];
          if (std::isnan(v)) {
            out[x] = 0.0f;
          } else if (!std::isfinite(v) || v < 0.0f) {
            return absl::InvalidArgumentError(
                absl::StrCat("depth image has an invalid value ", v,
                             " at pixel (", x, ", ", y, ")"));
          } else {
            out[x] = static_cast<float>(v * scale);
          }
        }
      }
      return depth;
    case CV_8U:
    case CV_8S:
      return absl::InvalidArgumentError(
          "depth image is 8-bit: a depth map needs 16-bit samples "
          "(PNG/PGM/TIFF) or 32-bit float TIFF");
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("depth image must be 16-bit unsigned or 32-bit float, "
                       "got OpenCV depth ",
                       image.depth()));
  }
}

absl::StatusOr<std::string> Encode(const cv::Mat& image) {
  std::vector<uchar> buffer;
  try {
    if (!cv::imencode(".png", image, buffer))
      return absl::InternalError("PNG encoder failed");
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("PNG encoder failed: ", e.what()));
  }
  return std::string(buffer.begin(), buffer.end());
}

}  // namespace

absl::StatusOr<std::string> ReadFileBytes(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  if (std::filesystem::is_directory(path, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": is a directory, not a file"));
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": cannot be opened for reading"));
  }
  const std::streamoff size = in.tellg();
  if (size < 0)
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": cannot tell its size"));
  std::string bytes(static_cast<size_t>(size), '\0');
  in.seekg(0);
  in.read(bytes.data(), size);
  if (in.gcount() != size) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": read error"));
  }
  return bytes;
}

absl::Status WriteFileBytes(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": cannot be opened for writing"));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out)
    return absl::InvalidArgumentError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

const char* FormatName(ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng:
      return "PNG";
    case ImageFormat::kJpeg:
      return "JPEG";
    case ImageFormat::kTiff:
      return "TIFF";
    case ImageFormat::kPnm:
      return "PNM";
    case ImageFormat::kBmp:
      return "BMP";
  }
  return "image";
}

absl::StatusOr<ImageHeader> ReadImageHeader(std::string_view bytes) {
  return ParseHeader(absl::string_view(bytes.data(), bytes.size()));
}

absl::StatusOr<cv::Mat> DecodeColorImage(std::string_view bytes,
                                         const ColorImageOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(ImageHeader header, ReadImageHeader(bytes));
  DISCERN_RETURN_IF_ERROR(CheckPixels(header, options.max_pixels));
  DISCERN_ASSIGN_OR_RETURN(cv::Mat image, Decode(bytes, header));
  return ToColor(std::move(image), options);
}

absl::StatusOr<cv::Mat> DecodeDepthImage(std::string_view bytes,
                                         double units_per_metre,
                                         int64_t max_pixels) {
  DISCERN_RETURN_IF_ERROR(CheckScale(units_per_metre));
  DISCERN_ASSIGN_OR_RETURN(ImageHeader header, ReadImageHeader(bytes));
  DISCERN_RETURN_IF_ERROR(CheckPixels(header, max_pixels));
  // The same refusals as ToDepth's, from the header.
  if (header.channels != 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("depth image must have 1 channel, got ", header.channels,
                     " (", FormatName(header.format), " header)"));
  }
  if (header.bits_per_sample <= 8) {
    return absl::InvalidArgumentError(absl::StrCat(
        "depth image is ", header.bits_per_sample,
        "-bit: a depth map needs 16-bit samples (PNG/PGM/TIFF) or 32-bit float "
        "TIFF (",
        FormatName(header.format), " header)"));
  }
  DISCERN_ASSIGN_OR_RETURN(cv::Mat image, Decode(bytes, header));
  return ToDepth(image, units_per_metre);
}

absl::StatusOr<cv::Mat> ReadColorImage(const std::string& path,
                                       const ColorImageOptions& options) {
  DISCERN_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(path));
  absl::StatusOr<cv::Mat> image = DecodeColorImage(bytes, options);
  if (!image.ok()) return WithPath(image.status(), path);
  return image;
}

absl::StatusOr<cv::Mat> ReadDepthImage(const std::string& path,
                                       double units_per_metre) {
  DISCERN_RETURN_IF_ERROR(CheckScale(units_per_metre));
  DISCERN_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(path));
  absl::StatusOr<cv::Mat> depth = DecodeDepthImage(bytes, units_per_metre);
  if (!depth.ok()) return WithPath(depth.status(), path);
  return depth;
}

absl::StatusOr<std::string> EncodePng(const cv::Mat& image) {
  if (image.empty()) return absl::InvalidArgumentError("image: is empty");
  if (image.depth() != CV_8U && image.depth() != CV_16U) {
    return absl::InvalidArgumentError(
        absl::StrCat("image: PNG needs 8- or 16-bit samples, got OpenCV depth ",
                     image.depth()));
  }
  cv::Mat bgr;
  switch (image.channels()) {
    case 1:
      return Encode(image);
    case 3:
      cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
      return Encode(bgr);
    case 4:
      cv::cvtColor(image, bgr, cv::COLOR_RGBA2BGRA);
      return Encode(bgr);
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "image: PNG needs 1, 3 or 4 channels, got ", image.channels()));
  }
}

absl::StatusOr<std::string> EncodeDepthPng(const cv::Mat& depth_m,
                                           double units_per_metre) {
  DISCERN_RETURN_IF_ERROR(CheckScale(units_per_metre));
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return absl::InvalidArgumentError(
        "depth_m: must be a non-empty CV_32FC1 image in metres");
  }
  cv::Mat raw(depth_m.rows, depth_m.cols, CV_16UC1);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* in = depth_m.ptr<float>(y);
    uint16_t* out = raw.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const float z = in[x];
      if (std::isnan(z) || z == 0.0f) {
        out[x] = 0;
        continue;
      }
      const double v = std::round(static_cast<double>(z) * units_per_metre);
      if (!std::isfinite(z) || z < 0.0f || v > 65535.0) {
        return absl::InvalidArgumentError(
            absl::StrCat("depth_m: value ", z, " m at pixel (", x, ", ", y,
                         ") is negative, infinite or beyond 65535 units at ",
                         units_per_metre, " units per metre"));
      }
      out[x] = static_cast<uint16_t>(v);
    }
  }
  return Encode(raw);
}

absl::Status WritePng(const std::string& path, const cv::Mat& image) {
  DISCERN_ASSIGN_OR_RETURN(std::string bytes, EncodePng(image));
  return WriteFileBytes(path, bytes);
}

absl::Status WriteDepthPng(const std::string& path, const cv::Mat& depth_m,
                           double units_per_metre) {
  DISCERN_ASSIGN_OR_RETURN(std::string bytes,
                           EncodeDepthPng(depth_m, units_per_metre));
  return WriteFileBytes(path, bytes);
}

}  // namespace discern::io
