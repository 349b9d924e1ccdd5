// Tests for core/io/image_io.h: real TUM / rgbd-sequence / grabber images,
// encode-decode round trips, and bad images and bytes.

#include "core/io/image_io.h"

#include <cstring>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/testing/image_bombs.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

std::string TempFile(const std::string& name) {
  return (fs::temp_directory_path() /
          absl::StrCat("discern_io_img_", getpid(), "_", name))
      .string();
}

TEST(ImageIoTest, TumDepthIsMetresAtScale5000) {
  DISCERN_REQUIRE_DATA(path, "tum/1_depth.png");
  ASSERT_OK_AND_ASSIGN(cv::Mat depth,
                       ReadDepthImage(path.string(), kTumDepthUnitsPerMetre));
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.size(), cv::Size(640, 480));
  int valid = 0;
  double min_z = 1e9, max_z = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      const uint16_t v = raw.at<uint16_t>(y, x);
      const float z = depth.at<float>(y, x);
      EXPECT_FLOAT_EQ(z, v / 5000.0f);
      if (v == 0) continue;
      ++valid;
      min_z = std::min<double>(min_z, z);
      max_z = std::max<double>(max_z, z);
    }
  }
  // A desk seen by a Kinect: readings between 0.4 m and 10 m, most of the image
  // valid.
  EXPECT_GT(valid, 640 * 480 / 2);
  EXPECT_GT(min_z, 0.4);
  EXPECT_LT(max_z, 10.0);
}

TEST(ImageIoTest, TumColorIsRgb) {
  DISCERN_REQUIRE_DATA(path, "tum/1.png");
  ASSERT_OK_AND_ASSIGN(cv::Mat rgb, ReadColorImage(path.string()));
  ASSERT_EQ(rgb.type(), CV_8UC3);
  ASSERT_EQ(rgb.size(), cv::Size(640, 480));
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  const cv::Vec3b a = rgb.at<cv::Vec3b>(200, 300),
                  b = bgr.at<cv::Vec3b>(200, 300);
  EXPECT_EQ(a[0], b[2]);
  EXPECT_EQ(a[2], b[0]);
}

TEST(ImageIoTest, Pgm16BitBigEndianMillimetres) {
  DISCERN_REQUIRE_DATA(path, "rgbd-sequence/depth/1.pgm");
  ASSERT_OK_AND_ASSIGN(
      cv::Mat depth,
      ReadDepthImage(path.string(), kMillimetreDepthUnitsPerMetre));
  ASSERT_EQ(depth.size(), cv::Size(640, 480));
  // Decode the first non-zero big-endian sample by hand.
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  int w, h, maxval;
  in >> magic >> w >> h >> maxval;
  in.get();
  ASSERT_EQ(magic, "P5");
  ASSERT_EQ(maxval, 65535);
  std::vector<unsigned char> data(static_cast<size_t>(w) * h * 2);
  in.read(reinterpret_cast<char*>(data.data()),
          static_cast<std::streamsize>(data.size()));
  int checked = 0;
  for (int i = 0; i < w * h && checked < 1000; i += 97) {
    const int v = data[2 * i] * 256 + data[2 * i + 1];
    EXPECT_FLOAT_EQ(depth.at<float>(i / w, i % w), v / 1000.0f);
    checked += v > 0;
  }
  EXPECT_GT(checked, 100);
  double max_z;
  cv::minMaxLoc(depth, nullptr, &max_z);
  EXPECT_GT(max_z, 1.0);
  EXPECT_LT(max_z, 12.0);
}

TEST(ImageIoTest, GrayKeepsOneChannelOnRequest) {
  DISCERN_REQUIRE_DATA(path, "images/box.png");
  ASSERT_OK_AND_ASSIGN(cv::Mat rgb, ReadColorImage(path.string()));
  EXPECT_EQ(rgb.type(), CV_8UC3);
  ASSERT_OK_AND_ASSIGN(cv::Mat gray,
                       ReadColorImage(path.string(), {.keep_gray = true}));
  EXPECT_EQ(gray.type(), CV_8UC1);
  EXPECT_EQ(gray.size(), cv::Size(324, 223));
}

cv::Mat Pattern() {
  cv::Mat rgb(7, 5, CV_8UC3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x)
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 40, y * 30, 255 - x - y);
  return rgb;
}

TEST(ImageIoTest, PngRoundTripsKeepRgbOrderAndDepth) {
  const cv::Mat rgb = Pattern();
  ASSERT_OK_AND_ASSIGN(std::string png, EncodePng(rgb));
  ASSERT_OK_AND_ASSIGN(cv::Mat back, DecodeColorImage(png));
  EXPECT_EQ(cv::norm(rgb, back, cv::NORM_INF), 0.0);

  cv::Mat depth(4, 6, CV_32FC1, cv::Scalar(0));
  depth.at<float>(1, 2) = 1.2346f;
  depth.at<float>(3, 5) = 4.0f;
  depth.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  ASSERT_OK_AND_ASSIGN(std::string dpng,
                       EncodeDepthPng(depth, kTumDepthUnitsPerMetre));
  ASSERT_OK_AND_ASSIGN(cv::Mat dback,
                       DecodeDepthImage(dpng, kTumDepthUnitsPerMetre));
  EXPECT_NEAR(dback.at<float>(1, 2), 1.2346f, 0.5 / 5000);
  EXPECT_FLOAT_EQ(dback.at<float>(3, 5), 4.0f);
  EXPECT_EQ(dback.at<float>(0, 0), 0.0f);

  cv::Mat raw16(2, 2, CV_16UC1, cv::Scalar(40000));
  ASSERT_OK_AND_ASSIGN(std::string p16, EncodePng(raw16));
  ASSERT_OK_AND_ASSIGN(cv::Mat d16, DecodeDepthImage(p16, 1000.0));
  EXPECT_FLOAT_EQ(d16.at<float>(1, 1), 40.0f);
}

TEST(ImageIoTest, JpegDecodesAndTruncatedJpegIsRejected) {
  std::vector<uchar> jpeg;
  cv::Mat big(64, 64, CV_8UC3, cv::Scalar(10, 120, 230));
  ASSERT_TRUE(cv::imencode(".jpg", big, jpeg));
  const std::string bytes(jpeg.begin(), jpeg.end());
  ASSERT_OK_AND_ASSIGN(cv::Mat rgb, DecodeColorImage(bytes));
  EXPECT_NEAR(rgb.at<cv::Vec3b>(10, 10)[0], 230,
              3);  // imencode took BGR, so R = 230
  EXPECT_THAT(DecodeColorImage(bytes.substr(0, bytes.size() / 2)),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("truncated JPEG")));
}

TEST(ImageIoTest, TruncatedAndCorruptPngBytesAreRejected) {
  ASSERT_OK_AND_ASSIGN(std::string png, EncodePng(Pattern()));
  for (size_t cut : {size_t{4}, size_t{20}, png.size() / 2, png.size() - 1}) {
    EXPECT_THAT(
        DecodeColorImage(png.substr(0, cut)),
        StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("truncated")))
        << cut;
  }
  EXPECT_THAT(DecodeColorImage(""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty")));
  std::string corrupt = png;
  for (size_t i = 40; i < corrupt.size() - 20; ++i)
    corrupt[i] = static_cast<char>(i * 7);
  EXPECT_THAT(DecodeColorImage(corrupt),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
  EXPECT_THAT(DecodeColorImage("definitely not an image"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unsupported image encoding")));
  // Bytes of a format outside the documented ones never reach OpenCV's other
  // codecs: a DICOM preamble (128 bytes, then "DICM") is refused at once
  // instead of letting GDCM allocate what its length fields claim.
  std::string dicom(128, '\0');
  dicom += "DICM";
  dicom += std::string("\x02\x00\x00\x00UL\x04\x00\xff\xff\xff\xff", 12);
  EXPECT_THAT(DecodeColorImage(dicom),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unsupported image encoding")));
}

TEST(ImageIoTest, BadDepthImagesAreRejected) {
  // An 8-bit "depth" image.
  ASSERT_OK_AND_ASSIGN(std::string gray8,
                       EncodePng(cv::Mat(3, 3, CV_8UC1, cv::Scalar(7))));
  EXPECT_THAT(DecodeDepthImage(gray8, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("8-bit")));
  const std::string path = TempFile("gray8.png");
  ASSERT_OK(WriteFileBytes(path, gray8));
  EXPECT_THAT(ReadDepthImage(path, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("gray8.png: depth image is 8-bit")));
  fs::remove(path);
  // Three channels.
  ASSERT_OK_AND_ASSIGN(std::string rgb16,
                       EncodePng(cv::Mat(3, 3, CV_16UC3, cv::Scalar(7, 8, 9))));
  EXPECT_THAT(DecodeDepthImage(rgb16, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("must have 1 channel, got 3")));
  // Scale.
  ASSERT_OK_AND_ASSIGN(std::string d16,
                       EncodePng(cv::Mat(3, 3, CV_16UC1, cv::Scalar(7))));
  EXPECT_THAT(DecodeDepthImage(d16, 0.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("units_per_metre")));
  EXPECT_THAT(DecodeDepthImage(d16, -5.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("units_per_metre")));
  EXPECT_THAT(ReadDepthImage("/nonexistent.png", 1000.0),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no such file")));
  // Depth beyond 16 bits at the TUM scale cannot be encoded.
  cv::Mat far(1, 1, CV_32FC1, cv::Scalar(20.0));
  EXPECT_THAT(EncodeDepthPng(far, kTumDepthUnitsPerMetre),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("beyond 65535 units")));
}

TEST(ImageIoTest, TruncatedPgmIsRejected) {
  DISCERN_REQUIRE_DATA(path, "rgbd-sequence/depth/1.pgm");
  ASSERT_OK_AND_ASSIGN(std::string bytes, ReadFileBytes(path.string()));
  EXPECT_THAT(DecodeDepthImage(
                  std::string_view(bytes).substr(0, bytes.size() / 2), 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
}

TEST(ImageIoTest, PpmTiffAndSixteenBitColour) {
  const cv::Mat rgb = Pattern();
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  for (const char* ext : {".ppm", ".tiff", ".bmp"}) {
    std::vector<uchar> bytes;
    ASSERT_TRUE(cv::imencode(ext, bgr, bytes));
    ASSERT_OK_AND_ASSIGN(cv::Mat back, DecodeColorImage(std::string(
                                           bytes.begin(), bytes.end())));
    EXPECT_EQ(cv::norm(rgb, back, cv::NORM_INF), 0.0) << ext;
  }
  // 16-bit colour is reduced to 8 bits: 65535 -> 255, 257 * 100 -> 100.
  cv::Mat rgb16(2, 2, CV_16UC3, cv::Scalar(65535, 25700, 0));
  ASSERT_OK_AND_ASSIGN(std::string png16, EncodePng(rgb16));
  ASSERT_OK_AND_ASSIGN(cv::Mat eight, DecodeColorImage(png16));
  EXPECT_EQ(eight.at<cv::Vec3b>(1, 1), cv::Vec3b(255, 100, 0));
  // Float TIFF depth in file units; NaN is no reading, negative values are
  // errors.
  cv::Mat depth_mm(2, 3, CV_32FC1, cv::Scalar(1500.0f));
  depth_mm.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();
  std::vector<uchar> tiff;
  ASSERT_TRUE(cv::imencode(".tiff", depth_mm, tiff));
  ASSERT_OK_AND_ASSIGN(
      cv::Mat depth,
      DecodeDepthImage(std::string(tiff.begin(), tiff.end()), 1000.0));
  EXPECT_FLOAT_EQ(depth.at<float>(1, 2), 1.5f);
  EXPECT_EQ(depth.at<float>(0, 1), 0.0f);
  depth_mm.at<float>(1, 0) = -2.0f;
  ASSERT_TRUE(cv::imencode(".tiff", depth_mm, tiff));
  EXPECT_THAT(DecodeDepthImage(std::string(tiff.begin(), tiff.end()), 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("invalid value -2 at pixel (0, 1)")));
}

// Bytes from the network may be anything: every single-byte corruption and
// every cut of PNG, JPEG and PGM streams gives an image or an InvalidArgument
// status, never a crash, hang or exception.
TEST(ImageIoTest, EveryByteFlipAndCutIsHandled) {
  std::vector<uchar> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", Pattern(), jpeg));
  std::vector<uchar> pgm;
  ASSERT_TRUE(
      cv::imencode(".pgm", cv::Mat(5, 4, CV_16UC1, cv::Scalar(3000)), pgm));
  std::vector<uchar> tiff;
  ASSERT_TRUE(
      cv::imencode(".tiff", cv::Mat(5, 4, CV_16UC1, cv::Scalar(3000)), tiff));
  ASSERT_OK_AND_ASSIGN(std::string png, EncodePng(Pattern()));
  ASSERT_OK_AND_ASSIGN(std::string png16,
                       EncodePng(cv::Mat(5, 4, CV_16UC1, cv::Scalar(3000))));
  for (const std::string& whole :
       {png, png16, std::string(jpeg.begin(), jpeg.end()),
        std::string(pgm.begin(), pgm.end()),
        std::string(tiff.begin(), tiff.end())}) {
    for (size_t i = 0; i < whole.size(); ++i) {
      std::string bytes = whole;
      bytes[i] = static_cast<char>(bytes[i] ^ 0x5a);
      for (const std::string& b : {bytes, whole.substr(0, i)}) {
        absl::StatusOr<cv::Mat> color = DecodeColorImage(b);
        if (!color.ok())
          EXPECT_EQ(color.status().code(), absl::StatusCode::kInvalidArgument);
        absl::StatusOr<cv::Mat> depth = DecodeDepthImage(b, 1000.0);
        if (!depth.ok())
          EXPECT_EQ(depth.status().code(), absl::StatusCode::kInvalidArgument);
      }
    }
  }
}

TEST(ImageIoTest, HugeHeaderSizesAreRejected) {
  ASSERT_OK_AND_ASSIGN(std::string png, EncodePng(Pattern()));
  png[16] = 0x7f;  // IHDR width's high byte (CRC is now wrong too, but the size
                   // check comes first)
  EXPECT_THAT(DecodeColorImage(png),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PNG header says")));
  std::vector<uchar> tiff;
  ASSERT_TRUE(
      cv::imencode(".tiff", cv::Mat(3, 2, CV_16UC1, cv::Scalar(5)), tiff));
  ASSERT_OK(
      DecodeDepthImage(std::string(tiff.begin(), tiff.end()), 1000.0).status());
  // Little-endian TIFF: set the ImageWidth entry of the first directory to
  // 70000 (a LONG).
  std::string big(tiff.begin(), tiff.end());
  const uint32_t ifd = static_cast<uint8_t>(big[4]) |
                       (static_cast<uint8_t>(big[5]) << 8) |
                       (static_cast<uint8_t>(big[6]) << 16) |
                       (static_cast<uint8_t>(big[7]) << 24);
  const uint16_t entries = static_cast<uint8_t>(big[ifd]) |
                           (static_cast<uint8_t>(big[ifd + 1]) << 8);
  for (uint16_t k = 0; k < entries; ++k) {
    const size_t e = ifd + 2 + 12 * k;
    if (static_cast<uint8_t>(big[e]) == 0 &&
        static_cast<uint8_t>(big[e + 1]) == 1) {  // tag 256
      big[e + 2] = 4;
      big[e + 3] = 0;
      const uint32_t w = 70000;
      std::memcpy(&big[e + 8], &w, 4);
    }
  }
  EXPECT_THAT(DecodeDepthImage(big, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("TIFF header says 70000x3")));
  EXPECT_THAT(DecodeDepthImage("P5\n100000 100000\n65535\n\x01\x02", 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PNM header says 100000x100000")));
}

std::string Encoded(const char* ext, const cv::Mat& image) {
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes)) << ext;
  return std::string(bytes.begin(), bytes.end());
}

TEST(ImageIoTest, HeadersOfEveryFormatAreReadWithoutDecoding) {
  struct Case {
    const char* ext;
    cv::Mat image;
    ImageFormat format;
    int channels;
    int bits;
  };
  const cv::Mat grey(7, 5, CV_8UC1, cv::Scalar(9));
  const cv::Mat grey16(7, 5, CV_16UC1, cv::Scalar(3000));
  const cv::Mat bgr = Pattern();
  cv::Mat bgra;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  const std::vector<Case> cases = {
      {".png", grey, ImageFormat::kPng, 1, 8},
      {".png", grey16, ImageFormat::kPng, 1, 16},
      {".png", bgr, ImageFormat::kPng, 3, 8},
      {".png", bgra, ImageFormat::kPng, 4, 8},
      {".jpg", grey, ImageFormat::kJpeg, 1, 8},
      {".jpg", bgr, ImageFormat::kJpeg, 3, 8},
      {".tiff", grey16, ImageFormat::kTiff, 1, 16},
      {".tiff", bgr, ImageFormat::kTiff, 3, 8},
      {".pgm", grey16, ImageFormat::kPnm, 1, 16},
      {".ppm", bgr, ImageFormat::kPnm, 3, 8},
      {".bmp", bgr, ImageFormat::kBmp, 3, 8},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(absl::StrCat(c.ext, " ", c.channels, "x", c.bits));
    ASSERT_OK_AND_ASSIGN(ImageHeader h,
                         ReadImageHeader(Encoded(c.ext, c.image)));
    EXPECT_EQ(h.format, c.format);
    EXPECT_EQ(h.width, 5);
    EXPECT_EQ(h.height, 7);
    EXPECT_EQ(h.channels, c.channels);
    EXPECT_EQ(h.bits_per_sample, c.bits);
  }
}

// A 211 KB PNG that decodes to 16384 x 16384 pixels (268 MB as grey, 805 MB as
// RGB; cv::imdecode takes about 0.8 s and 320 MB for it) is refused from its
// header before anything is allocated.
TEST(ImageIoTest, DecompressionBombIsRefusedFromItsHeader) {
  const std::string small = discern::testing::PngBomb(64, 48);
  ASSERT_OK_AND_ASSIGN(cv::Mat decoded, DecodeColorImage(small));
  EXPECT_EQ(decoded.size(), cv::Size(64, 48));  // the generator makes real PNGs

  const std::string bomb = discern::testing::PngBomb(16384, 16384);
  EXPECT_LT(bomb.size(), 300000u);
  const absl::Time start = absl::Now();
  EXPECT_THAT(DecodeColorImage(bomb),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PNG header says 16384x16384 = 268435456 "
                                 "pixels, more than the 16777216")));
  EXPECT_THAT(DecodeDepthImage(bomb, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PNG header says 16384x16384")));
  EXPECT_LT(absl::Now() - start, absl::Milliseconds(100));
  // A smaller budget of the caller's.
  EXPECT_THAT(DecodeColorImage(small, {.max_pixels = 1000}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("more than the 1000")));
  // Depth prerequisites come from the header too.
  EXPECT_THAT(DecodeDepthImage(small, 1000.0),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("depth image is 1-bit")));
  // A BMP whose header claims 100000 pixels per row.
  std::string bmp = Encoded(".bmp", Pattern());
  const int32_t wide = 100000;
  std::memcpy(&bmp[18], &wide, 4);
  EXPECT_THAT(DecodeColorImage(bmp),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("BMP header says 100000x7")));
}

// A JPEG cut short or zeroed in the middle, but still ending in its
// end-of-image marker: libjpeg would fill the missing part with grey and
// cv::imdecode would return that image; here it is an error.
TEST(ImageIoTest, CutOrCorruptJpegWithAnEndMarkerIsRefused) {
  cv::Mat noise(120, 160, CV_8UC3);
  cv::randu(noise, 0, 255);
  const std::string jpeg = Encoded(".jpg", noise);
  ASSERT_OK_AND_ASSIGN(cv::Mat ours, DecodeColorImage(jpeg));
  const cv::Mat buffer(1, static_cast<int>(jpeg.size()), CV_8UC1,
                       const_cast<char*>(jpeg.data()));
  cv::Mat theirs = cv::imdecode(buffer, cv::IMREAD_COLOR);
  cv::cvtColor(theirs, theirs, cv::COLOR_BGR2RGB);
  EXPECT_EQ(cv::norm(ours, theirs, cv::NORM_INF), 0.0);  // same pixels

  const std::string cut =
      jpeg.substr(0, jpeg.size() / 2) + std::string("\xff\xd9", 2);
  EXPECT_THAT(
      DecodeColorImage(cut),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("corrupt JPEG")));
  std::string zeroed = jpeg;
  for (size_t i = jpeg.size() / 2; i < jpeg.size() / 2 + 64; ++i)
    zeroed[i] = '\0';
  EXPECT_THAT(
      DecodeColorImage(zeroed),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("corrupt JPEG")));
  std::vector<uchar> progressive;
  ASSERT_TRUE(cv::imencode(".jpg", noise, progressive,
                           {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  const std::string p(progressive.begin(), progressive.end());
  ASSERT_OK(DecodeColorImage(p).status());
  EXPECT_THAT(
      DecodeColorImage(p.substr(0, p.size() / 2) + std::string("\xff\xd9", 2)),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("corrupt JPEG")));
  // Grey JPEGs stay grey with keep_gray.
  ASSERT_OK_AND_ASSIGN(
      cv::Mat grey,
      DecodeColorImage(Encoded(".jpg", cv::Mat(8, 8, CV_8UC1, cv::Scalar(90))),
                       {.keep_gray = true}));
  EXPECT_EQ(grey.type(), CV_8UC1);
  EXPECT_NEAR(grey.at<uchar>(3, 3), 90, 2);
}

}  // namespace
}  // namespace discern::io
