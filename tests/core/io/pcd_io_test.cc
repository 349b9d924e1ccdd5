// Tests for core/io/pcd_io.h: real PCL sample clouds, round trips in every PCD
// data format, and malformed files written into a temporary folder, each of
// which must give a precise error.

#include "core/io/pcd_io.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/status_matchers.h"
#include "tests/testing/temp_dir.h"
#include "tests/testing/test_data.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::discern::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
}

// A 3x2 organized cloud with one NaN point, distinct colours and labels.
PointCloud SmallCloud() {
  PointCloud cloud = PointCloud::Organized(3, 2);
  cloud.colors.resize(6);
  for (int i = 0; i < 6; ++i) {
    cloud.points[i] =
        Eigen::Vector3f(0.1f * i - 0.2f, 0.05f * i, 1.0f + 0.25f * i);
    cloud.colors[i] =
        Rgb8{static_cast<uint8_t>(10 * i + 1), static_cast<uint8_t>(200 - i),
             static_cast<uint8_t>(i)};
  }
  cloud.points[4] = InvalidPoint();
  return cloud;
}

void ExpectSameCloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.HasColors(), b.HasColors());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(IsValidPoint(a.points[i]), IsValidPoint(b.points[i])) << i;
    if (IsValidPoint(a.points[i]))
      EXPECT_LT((a.points[i] - b.points[i]).norm(), 1e-6f) << i;
    if (a.HasColors()) EXPECT_EQ(a.colors[i], b.colors[i]) << i;
  }
}

TEST(PcdIoTest, RoundTripsInEveryFormatWithRgbAndRgba) {
  TempDir tmp;
  const PointCloud cloud = SmallCloud();
  const std::vector<int32_t> labels = {0, 1, 2, 23, 0, 31};
  for (PcdDataFormat format : {PcdDataFormat::kAscii, PcdDataFormat::kBinary,
                               PcdDataFormat::kBinaryCompressed}) {
    for (bool rgba : {false, true}) {
      SCOPED_TRACE(
          absl::StrCat("format ", static_cast<int>(format), " rgba ", rgba));
      const std::string path = tmp.File("cloud.pcd");
      ASSERT_OK(
          WritePcd(path, cloud, {.data_format = format, .rgba = rgba}, labels));
      ASSERT_OK_AND_ASSIGN(PcdContents back, ReadPcdContents(path));
      EXPECT_EQ(back.data_format, format);
      ExpectSameCloud(cloud, back.cloud);
      EXPECT_EQ(back.labels, labels);
      // The NaN point keeps its slot in the organized grid.
      EXPECT_FALSE(IsValidPoint(back.cloud.at(1, 1)));
    }
  }
}

TEST(PcdIoTest, UnorganizedCloudWithoutColoursRoundTrips) {
  TempDir tmp;
  PointCloud cloud =
      PointCloud::Unorganized({{1, 2, 3}, {-1, 0.5f, 2}, {0, 0, 0.3f}});
  ASSERT_OK(WritePcd(tmp.File("u.pcd"), cloud,
                     {.data_format = PcdDataFormat::kBinary}));
  ASSERT_OK_AND_ASSIGN(PointCloud back, ReadPcd(tmp.File("u.pcd")));
  EXPECT_FALSE(back.IsOrganized());
  EXPECT_FALSE(back.HasColors());
  ExpectSameCloud(cloud, back);
}

TEST(PcdIoTest, HandWrittenAsciiWithDoublesAndNan) {
  TempDir tmp;
  WriteText(tmp.File("a.pcd"),
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 8 8 4\nTYPE F F "
            "F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\n"
            "VIEWPOINT 1 2 3 1 0 0 0\nPOINTS 4\nDATA ascii\n0.5 0.25 2\nnan "
            "nan nan\n-1 0 1.5\n0 nan 3\n");
  ASSERT_OK_AND_ASSIGN(PcdContents c, ReadPcdContents(tmp.File("a.pcd")));
  ASSERT_EQ(c.cloud.size(), 4u);
  EXPECT_TRUE(c.cloud.IsOrganized());
  EXPECT_FLOAT_EQ(c.cloud.at(0, 0).x(), 0.5f);
  EXPECT_FLOAT_EQ(c.cloud.at(0, 1).z(), 1.5f);
  EXPECT_FALSE(IsValidPoint(c.cloud.at(1, 0)));
  // Partly NaN is no reading: the whole point becomes NaN.
  EXPECT_TRUE(std::isnan(c.cloud.at(1, 1).x()));
  EXPECT_EQ(c.cloud.CountValid(), 2u);
  EXPECT_TRUE(c.sensor_pose.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST(PcdIoTest, RealCloudsLoad) {
  DISCERN_REQUIRE_DATA(office, "pcl/office1.pcd");
  ASSERT_OK_AND_ASSIGN(PointCloud o,
                       ReadPcd(office.string()));  // xyz + float-packed rgb
  EXPECT_EQ(o.width, 640);
  EXPECT_EQ(o.height, 480);
  EXPECT_TRUE(o.HasColors());
  EXPECT_GT(o.CountValid(), 200000u);
  EXPECT_OK(Validate(o));

  DISCERN_REQUIRE_DATA(people, "pcl/five_people.pcd");
  ASSERT_OK_AND_ASSIGN(PointCloud p,
                       ReadPcd(people.string()));  // xyz + U32 rgba
  EXPECT_TRUE(p.IsOrganized());
  EXPECT_TRUE(p.HasColors());

  DISCERN_REQUIRE_DATA(milk, "pcl/milk.pcd");
  ASSERT_OK_AND_ASSIGN(PointCloud m, ReadPcd(milk.string()));  // unorganized
  EXPECT_FALSE(m.IsOrganized());
  EXPECT_EQ(m.size(), 12575u);
  EXPECT_EQ(m.CountValid(), 12575u);

  // Colour images look like images: not all one colour.
  size_t differing = 0;
  for (size_t i = 1; i < o.size(); ++i)
    differing += !(o.colors[i] == o.colors[0]);
  EXPECT_GT(differing, o.size() / 2);
}

TEST(PcdIoTest, OrganizedColouredCloudBecomesFrame) {
  DISCERN_REQUIRE_DATA(path, "pcl/office1.pcd");
  ReadPcdFrameOptions options;
  options.intrinsics.cx = 320;
  options.intrinsics.cy = 240;
  options.timestamp_ns = 42;
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, ReadPcdFrame(path.string(), options));
  EXPECT_OK(Validate(frame));
  EXPECT_EQ(frame.frame_id, "office1");
  EXPECT_EQ(frame.timestamp_ns, 42);
  EXPECT_EQ(frame.color_format, ColorFormat::kRgb8);
  EXPECT_EQ(frame.range_kind, RangeKind::kPoints);
  EXPECT_DOUBLE_EQ(frame.range_intrinsics.cx, 320.0);
  EXPECT_DOUBLE_EQ(frame.color_intrinsics.cx, 320.0);
  EXPECT_TRUE(frame.range_to_color.isApprox(Eigen::Isometry3d::Identity()));
  const Rgb8 c = frame.points.colors[100 * 640 + 200];
  EXPECT_EQ(frame.color.at<cv::Vec3b>(100, 200), cv::Vec3b(c.r, c.g, c.b));

  ReadPcdFrameOptions wrong;
  wrong.intrinsics = KinectIntrinsics().Scaled(0.5);
  EXPECT_THAT(ReadPcdFrame(path.string(), wrong),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("differs from the cloud's 640x480")));
}

TEST(PcdIoTest, ColourlessCloudIsNoFrame) {
  TempDir tmp;
  ASSERT_OK(WritePcd(tmp.File("u.pcd"), PointCloud::Unorganized({{1, 2, 3}})));
  EXPECT_THAT(
      ReadPcdFrame(tmp.File("u.pcd")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no rgb/rgba")));
  PointCloud grey = SmallCloud();
  grey.colors.clear();
  ASSERT_OK(WritePcd(tmp.File("g.pcd"), grey));
  ReadPcdFrameOptions options;
  options.intrinsics = KinectIntrinsics();
  EXPECT_THAT(
      ReadPcdFrame(tmp.File("g.pcd"), options),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no rgb/rgba")));
}

TEST(PcdIoTest, UnorganizedCloudIsSeenByAVirtualCameraThatSeesAllOfIt) {
  // Four coloured points in front of the origin, one far off-axis: the
  // virtual camera's field of view is just wide enough for it, each point
  // lands on its own pixel with its colour, and the nearest of two points on
  // one ray owns the pixel.
  PointCloud cloud = PointCloud::Unorganized({{0.0f, 0.0f, 1.0f},
                                              {0.5f, 0.1f, 1.0f},
                                              {-0.2f, -0.3f, 2.0f},
                                              {0.0f, 0.0f, 2.0f}});
  cloud.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {9, 9, 9}};
  TempDir tmp;
  ASSERT_OK(WritePcd(tmp.File("u.pcd"), cloud));
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, ReadPcdFrame(tmp.File("u.pcd")));
  ASSERT_EQ(frame.color.size(), cv::Size(640, 480));
  ASSERT_TRUE(frame.points.IsOrganized());
  EXPECT_EQ(frame.range_kind, RangeKind::kPoints);
  EXPECT_OK(Validate(frame));
  const CameraIntrinsics& k = frame.color_intrinsics;
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_DOUBLE_EQ(k.cy, 239.5);
  // The widest point, x/z = 0.5, lands on the image's last column.
  EXPECT_NEAR(k.fx, 319.5 / 0.5, 1e-9);
  EXPECT_EQ(frame.points.CountValid(), 3u);
  for (int i : {0, 1, 2}) {
    const Eigen::Vector3f& p = cloud.points[i];
    const int u = static_cast<int>(std::lround(k.fx * p.x() / p.z() + k.cx));
    const int v = static_cast<int>(std::lround(k.fy * p.y() / p.z() + k.cy));
    EXPECT_EQ(frame.points.at(u, v), p) << i;
    const cv::Vec3b c = frame.color.at<cv::Vec3b>(v, u);
    EXPECT_EQ(
        c, cv::Vec3b(cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b))
        << i;
  }
  EXPECT_EQ(frame.points.at(639, 303), cloud.points[1]);  // the last column
}

TEST(PcdIoTest, UnorganizedCloudBehindItsOriginNeedsACamera) {
  PointCloud cloud = PointCloud::Unorganized({{0, 0, 1}, {0, 0, -1}});
  cloud.colors = {{1, 2, 3}, {4, 5, 6}};
  EXPECT_THAT(VirtualCameraFor(cloud, 640, 480),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("1 of 2 points are not in front")));
  // Through given intrinsics, what the camera cannot see is not in the frame.
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame,
                       FrameFromUnorganizedCloud(cloud, KinectIntrinsics()));
  EXPECT_EQ(frame.points.CountValid(), 1u);
  PointCloud away = PointCloud::Unorganized({{0, 0, -1}});
  away.colors = {{1, 2, 3}};
  EXPECT_THAT(FrameFromUnorganizedCloud(away, KinectIntrinsics()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("none of its 1 points falls inside")));
}

// ---- Bad files ----

const char kHeader3[] =
    "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
    "2\nHEIGHT 1\nPOINTS 2\n";

TEST(PcdIoTest, DecodesFromMemoryAsFromFile) {
  DISCERN_REQUIRE_DATA(path, "mosd/learn/learn3.pcd");
  ASSERT_OK_AND_ASSIGN(PcdContents from_file, ReadPcdContents(path.string()));
  ASSERT_OK_AND_ASSIGN(PcdContents from_bytes,
                       DecodePcd(ReadAll(path.string())));
  ExpectSameCloud(from_file.cloud, from_bytes.cloud);
  EXPECT_EQ(from_file.labels, from_bytes.labels);
  EXPECT_EQ(from_bytes.data_format, PcdDataFormat::kBinaryCompressed);
  EXPECT_THAT(DecodePcd(""), StatusIs(absl::StatusCode::kInvalidArgument,
                                      HasSubstr("DATA: missing")));
}

TEST(PcdIoTest, MissingFileIsNotFound) {
  EXPECT_THAT(ReadPcd("/nonexistent/cloud.pcd"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no such file")));
}

TEST(PcdIoTest, TruncatedFilesAreRejected) {
  TempDir tmp;
  const PointCloud cloud = SmallCloud();
  for (PcdDataFormat format : {PcdDataFormat::kAscii, PcdDataFormat::kBinary,
                               PcdDataFormat::kBinaryCompressed}) {
    SCOPED_TRACE(static_cast<int>(format));
    ASSERT_OK(WritePcd(tmp.File("whole.pcd"), cloud, {.data_format = format}));
    const std::string whole = ReadAll(tmp.File("whole.pcd"));
    // PCL pads binary files, so cut well inside the body: 30 bytes after the
    // DATA line (6 points need 96).
    const size_t body = whole.find('\n', whole.find("DATA ")) + 1;
    WriteText(tmp.File("cut.pcd"), whole.substr(0, body + 30));
    EXPECT_THAT(ReadPcd(tmp.File("cut.pcd")),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         AllOf(HasSubstr("cut.pcd"), HasSubstr("truncated"))));
  }
  // Cut inside the header.
  WriteText(tmp.File("header.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE 4 4");
  EXPECT_THAT(
      ReadPcd(tmp.File("header.pcd")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("DATA: missing")));
}

TEST(PcdIoTest, TruncatedRealSceneIsRejected) {
  DISCERN_REQUIRE_DATA(path, "mosd/learn/learn0.pcd");
  TempDir tmp;
  const std::string whole = ReadAll(path.string());
  WriteText(tmp.File("half.pcd"), whole.substr(0, whole.size() / 2));
  EXPECT_THAT(ReadPcd(tmp.File("half.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("truncated PCD: binary_compressed body has")));
}

TEST(PcdIoTest, CorruptCompressedBodyIsRejected) {
  TempDir tmp;
  ASSERT_OK(WritePcd(tmp.File("whole.pcd"), SmallCloud(),
                     {.data_format = PcdDataFormat::kBinaryCompressed}));
  std::string bytes = ReadAll(tmp.File("whole.pcd"));
  const size_t body = bytes.find("DATA binary_compressed\n") + 23;
  // Keep the size header, scramble the LZF stream.
  for (size_t i = body + 8; i < bytes.size(); ++i)
    bytes[i] = static_cast<char>(0xE0 | (i & 0x1f));
  WriteText(tmp.File("corrupt.pcd"), bytes);
  EXPECT_THAT(
      ReadPcd(tmp.File("corrupt.pcd")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("corrupt PCD")));
  // A size header that disagrees with the points.
  bytes = ReadAll(tmp.File("whole.pcd"));
  const uint32_t wrong = 12345;
  std::memcpy(&bytes[body + 4], &wrong, 4);
  WriteText(tmp.File("sizes.pcd"), bytes);
  EXPECT_THAT(ReadPcd(tmp.File("sizes.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("decompresses to 12345 bytes")));
}

// A tiny file whose header promises 1.2 GB of points is refused before anything
// is allocated.
TEST(PcdIoTest, CompressionBombIsRejected) {
  TempDir tmp;
  std::string bytes =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH "
      "100000000\nHEIGHT 1\nPOINTS 100000000\n"
      "DATA binary_compressed\n";
  const uint32_t sizes[2] = {16, 1200000000};
  bytes.append(reinterpret_cast<const char*>(sizes), 8);
  bytes.append(16, '\0');
  WriteText(tmp.File("bomb.pcd"), bytes);
  EXPECT_THAT(
      ReadPcd(tmp.File("bomb.pcd")),
      StatusIs(
          absl::StatusCode::kInvalidArgument,
          HasSubstr(
              "16 compressed bytes cannot hold 1200000000 bytes of points")));
}

TEST(PcdIoTest, MissingCoordinateFieldIsNamed) {
  TempDir tmp;
  WriteText(tmp.File("f.pcd"),
            "VERSION 0.7\nFIELDS x y rgb\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 "
            "1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
            "DATA ascii\n1 2 0\n");
  EXPECT_THAT(ReadPcd(tmp.File("f.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("no 'z' field (fields are x y rgb)")));
}

TEST(PcdIoTest, WrongFieldSizesAreNamed) {
  TempDir tmp;
  WriteText(tmp.File("s.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 2 4\nTYPE F F F\nWIDTH "
            "1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(ReadPcd(tmp.File("s.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("field 'y' is F with size 2")));
  WriteText(tmp.File("u.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F U\nWIDTH "
            "1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(ReadPcd(tmp.File("u.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("field 'z': must be one F4 or F8 value")));
  WriteText(tmp.File("c.pcd"),
            "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 2\nTYPE F F F U\nWIDTH "
            "1\nPOINTS 1\nDATA ascii\n1 2 3 4\n");
  EXPECT_THAT(ReadPcd(tmp.File("c.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("field 'rgb': must be one 4-byte value")));
  WriteText(tmp.File("n.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS "
            "1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(ReadPcd(tmp.File("n.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("SIZE: has 2 entries for 3 FIELDS")));
}

TEST(PcdIoTest, WidthTimesHeightMustMatchPoints) {
  TempDir tmp;
  WriteText(tmp.File("w.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH "
            "2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n"
            "1 2 3\n1 2 3\n1 2 3\n");
  EXPECT_THAT(ReadPcd(tmp.File("w.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("WIDTH x HEIGHT = 2 x 2 = 4 but POINTS = 3")));
}

TEST(PcdIoTest, InfiniteCoordinatesAreRejected) {
  TempDir tmp;
  WriteText(tmp.File("a.pcd"),
            std::string(kHeader3) + "DATA ascii\n1 2 3\n1 inf 3\n");
  EXPECT_THAT(ReadPcd(tmp.File("a.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("point 1: infinite y coordinate")));
  std::string binary = std::string(kHeader3) + "DATA binary\n";
  const float values[6] = {1, 2, 3,
                           4, 5, std::numeric_limits<float>::infinity()};
  binary.append(reinterpret_cast<const char*>(values), sizeof(values));
  WriteText(tmp.File("b.pcd"), binary);
  EXPECT_THAT(ReadPcd(tmp.File("b.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD point 1 (column 1, row 0): infinite")));
}

TEST(PcdIoTest, GarbageAndWrongAsciiRowsAreRejected) {
  TempDir tmp;
  WriteText(tmp.File("g.pcd"), "this is not a point cloud\n\x01\x02\x03");
  EXPECT_THAT(ReadPcd(tmp.File("g.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown header line")));
  WriteText(tmp.File("r.pcd"),
            std::string(kHeader3) + "DATA ascii\n1 2 3\n1 2\n");
  EXPECT_THAT(
      ReadPcd(tmp.File("r.pcd")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("ascii point 1 has 2 values, the header needs 3")));
  WriteText(tmp.File("x.pcd"), std::string(kHeader3) + "DATA zip\n");
  EXPECT_THAT(ReadPcd(tmp.File("x.pcd")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown format 'zip'")));
}

TEST(PcdIoTest, NonNumericAsciiValueIsNamed) {
  TempDir tmp;
  WriteText(tmp.File("t.pcd"),
            std::string(kHeader3) + "DATA ascii\n1 2 3\n1 abc 3\n");
  EXPECT_THAT(
      ReadPcd(tmp.File("t.pcd")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("ascii point 1 field 'y' has 'abc', not a number")));
}

// A header without points decodes to an empty cloud in every format, without
// PCL (which would read a binary_compressed size header from the empty body).
TEST(PcdIoTest, EmptyCloudLoads) {
  for (const char* format : {"ascii", "binary", "binary_compressed"}) {
    SCOPED_TRACE(format);
    ASSERT_OK_AND_ASSIGN(
        PcdContents contents,
        DecodePcd(absl::StrCat("VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 "
                               "4\nTYPE F F F U\nWIDTH 0\nHEIGHT 1\nPOINTS "
                               "0\nDATA ",
                               format)));
    EXPECT_TRUE(contents.cloud.empty());
    EXPECT_FALSE(contents.cloud.HasColors());
    EXPECT_TRUE(contents.labels.empty());
    EXPECT_OK(Validate(contents.cloud));
  }
}

// PCL reads the DATA format case-sensitively and by prefix, so a format this
// reader took for another (the fuzzer's "binary_compressEd", checked as
// binary_compressed, copied by PCL as 768 plain binary bytes from a 520-byte
// body) must be refused, naming DATA, before PCL sees it.
TEST(PcdIoTest, DataFormatMustBeSpelledAsPclWritesIt) {
  for (const char* format : {"binary_compressEd", "BINARY", "Ascii",
                             "binary_compressed2", "binaryx"}) {
    SCOPED_TRACE(format);
    std::string bytes = absl::StrCat(kHeader3, "DATA ", format, "\n");
    // A binary_compressed size header for the 24 bytes of 2 points, then 16
    // bytes: too short for the plain binary body PCL would copy.
    const uint32_t sizes[2] = {16, 24};
    bytes.append(reinterpret_cast<const char*>(sizes), 8);
    bytes.append(16, '\x01');
    EXPECT_THAT(DecodePcd(bytes),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         HasSubstr(absl::StrCat("PCD header DATA: unknown "
                                                "format '",
                                                format, "'"))));
  }
}

// Header lines that PCL reads differently from this reader (or not at all) are
// refused with the line named: PCL ends the header at a line of blanks,
// replaces a repeated line, needs FIELDS, SIZE, TYPE, COUNT, POINTS in this
// order (TYPE is typed with SIZE's sizes, POINTS allocates with the point step
// known so far) and reads no points without POINTS.
TEST(PcdIoTest, HeaderLinesPclReadsDifferentlyAreNamed) {
  const std::string fields = "VERSION 0.7\nFIELDS x y z\n";
  const std::string sizes = "SIZE 4 4 4\nTYPE F F F\n";
  const std::string rest = "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  ASSERT_OK(DecodePcd(fields + sizes + "COUNT 1 1 1\n" + rest));
  EXPECT_THAT(DecodePcd(fields + " \t\n" + sizes + rest),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header line 3: holds only blanks")));
  EXPECT_THAT(DecodePcd(fields + "\r\n" + sizes + rest),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header line 3: holds only blanks")));
  EXPECT_THAT(DecodePcd(fields + "FIELDS x y z\n" + sizes + rest),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header FIELDS: is given twice")));
  EXPECT_THAT(DecodePcd(fields + "COLUMNS x y z\n" + sizes + rest),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header COLUMNS: is given twice")));
  EXPECT_THAT(
      DecodePcd(fields + "TYPE F F F\nSIZE 4 4 4\n" + rest),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("PCD header TYPE: comes before SIZE (the order is")));
  EXPECT_THAT(DecodePcd(fields + sizes + "WIDTH 1\nPOINTS 1\nCOUNT 1 1 1\n" +
                        "DATA ascii\n1 2 3\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header COUNT: comes after POINTS")));
  EXPECT_THAT(DecodePcd(fields + sizes + "COUNT\n" + rest),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("COUNT: has 0 entries for 3 FIELDS")));
  EXPECT_THAT(DecodePcd(fields + sizes +
                        "WIDTH 2\nHEIGHT 1\nDATA ascii\n"
                        "1 2 3\n4 5 6\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("PCD header POINTS: missing (WIDTH x HEIGHT "
                                 "= 2)")));
}

// Sizes PCL would hold in 32-bit integers, or multiply past 64 bits, are
// refused before anything is allocated.
TEST(PcdIoTest, OversizedPointsAndGridsAreRefused) {
  EXPECT_THAT(
      DecodePcd("VERSION 0.7\nFIELDS x y z d\nSIZE 4 4 4 8\nTYPE F F F "
                "F\nCOUNT 1 1 1 200000\nWIDTH 1\nPOINTS 1\nDATA binary\n"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("a point of 1600012 bytes (SIZE x COUNT over the "
                         "fields) is over 1048576")));
  EXPECT_THAT(
      DecodePcd("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH "
                "4294967296\nHEIGHT 4294967296\nPOINTS 0\nDATA binary\n"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("PCD header WIDTH: 4294967296 is too large")));
}

// Single-byte corruptions (every third byte) and cuts (every fifth) of a small
// compressed file give a value or an InvalidArgument status: never a crash, a
// hang or an exception.
TEST(PcdIoTest, EveryByteFlipAndCutIsHandled) {
  TempDir tmp;
  ASSERT_OK(WritePcd(tmp.File("w.pcd"), SmallCloud(),
                     {.data_format = PcdDataFormat::kBinaryCompressed},
                     {1, 2, 3, 4, 5, 6}));
  const std::string padded = ReadAll(tmp.File("w.pcd"));
  // PCL pads the file to a page; keep the header, the size words and the
  // compressed bytes.
  const size_t body = padded.find("DATA binary_compressed\n") + 23;
  uint32_t compressed = 0;
  std::memcpy(&compressed, padded.data() + body, 4);
  const std::string whole = padded.substr(0, body + 8 + compressed);
  ASSERT_LT(whole.size(), 1000u);
  int rejected = 0;
  for (size_t i = 0; i < whole.size(); ++i) {
    std::string bytes = whole;
    bytes[i] = static_cast<char>(bytes[i] ^ 0x5a);
    WriteText(tmp.File("f.pcd"), bytes);
    absl::StatusOr<PcdContents> c = ReadPcdContents(tmp.File("f.pcd"));
    if (!c.ok()) {
      EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument)
          << i << ": " << c.status();
      ++rejected;
    } else {
      EXPECT_OK(Validate(c->cloud)) << i;
    }
    WriteText(tmp.File("c.pcd"), whole.substr(0, i));
    absl::StatusOr<PcdContents> cut = ReadPcdContents(tmp.File("c.pcd"));
    if (!cut.ok())
      EXPECT_EQ(cut.status().code(), absl::StatusCode::kInvalidArgument) << i;
  }
  EXPECT_GT(rejected, 20);
}

}  // namespace
}  // namespace discern::io
