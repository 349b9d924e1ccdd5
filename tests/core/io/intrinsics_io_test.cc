// Tests for core/io/intrinsics_io.h: every format reads the same camera, the
// PCL grabber XML of the shared data reads as documented, and missing or bad
// fields give errors naming the field.

#include "core/io/intrinsics_io.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "opencv2/core/persistence.hpp"
#include "tests/testing/status_matchers.h"
#include "tests/testing/test_data.h"

namespace discern::io {
namespace {

using ::discern::testing::StatusIs;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class IntrinsicsIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / absl::StrCat("discern_io_intr_", getpid());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  fs::path dir_;
};

CameraIntrinsics Camera() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 520.9;
  k.fy = 521.0;
  k.cx = 325.1;
  k.cy = 249.7;
  k.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};
  return k;
}

void ExpectSame(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_DOUBLE_EQ(a.fx, b.fx);
  EXPECT_DOUBLE_EQ(a.fy, b.fy);
  EXPECT_DOUBLE_EQ(a.cx, b.cx);
  EXPECT_DOUBLE_EQ(a.cy, b.cy);
  for (int i = 0; i < 5; ++i)
    EXPECT_DOUBLE_EQ(a.distortion[i], b.distortion[i]) << i;
}

TEST_F(IntrinsicsIoTest, JsonRoundTrips) {
  const std::string path = (dir_ / "k.json").string();
  ASSERT_OK(WriteIntrinsicsJson(path, Camera()));
  ASSERT_OK_AND_ASSIGN(CameraIntrinsics k, ReadIntrinsics(path));
  ExpectSame(k, Camera());
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics plain,
      ParseIntrinsics(
          R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5,
                                           "cy": 239.5})"));
  ExpectSame(plain, KinectIntrinsics());
}

TEST_F(IntrinsicsIoTest, OpenCvYamlAndXmlWrittenByFileStorage) {
  const CameraIntrinsics c = Camera();
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << c.distortion[0], c.distortion[1],
                     c.distortion[2], c.distortion[3], c.distortion[4]);
  for (const char* ext : {".yaml", ".xml"}) {
    const std::string path = (dir_ / absl::StrCat("calib", ext)).string();
    {
      cv::FileStorage fs(path, cv::FileStorage::WRITE);
      fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix"
         << K << "distortion_coefficients" << D;
    }
    ASSERT_OK_AND_ASSIGN(CameraIntrinsics k, ReadIntrinsics(path));
    ExpectSame(k, c);
  }
}

TEST_F(IntrinsicsIoTest, RosStyleYamlWithShortNames) {
  const std::string path =
      Write("ros.yaml",
            "%YAML:1.0\nwidth: 640\nheight: 480\n"
            "K: [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0]\n"
            "D: [0.0, 0.0, 0.0, 0.0, 0.0]\n");
  ASSERT_OK_AND_ASSIGN(CameraIntrinsics k, ReadIntrinsics(path));
  ExpectSame(k, KinectIntrinsics());
}

TEST_F(IntrinsicsIoTest, PclGrabberXmlOfTheSharedData) {
  DISCERN_REQUIRE_DATA(path,
                       "pcl/grabber_sequences/"
                       "camera_intrinsics_frame_20121214T142255.814212.xml");
  EXPECT_THAT(ReadIntrinsics(path.string()),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("stores no image size")));
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics k,
      ReadIntrinsics(path.string(), {.width = 640, .height = 480}));
  EXPECT_DOUBLE_EQ(k.fx, 525.0);
  EXPECT_DOUBLE_EQ(k.fy, 525.0);
  EXPECT_DOUBLE_EQ(k.cx, 320.0);
  EXPECT_DOUBLE_EQ(k.cy, 240.0);
  ASSERT_OK_AND_ASSIGN(PclGrabberCalibration c,
                       ReadPclGrabberCalibration(path.string(), 640, 480));
  EXPECT_DOUBLE_EQ(c.depth_units_per_metre, 1000.0);
  EXPECT_DOUBLE_EQ(c.depth.cx, 320.0);
}

TEST_F(IntrinsicsIoTest, MissingFieldsAreNamed) {
  EXPECT_THAT(
      ReadIntrinsics(Write(
          "a.json",
          R"({"width": 640, "height": 480, "fx": 525, "cx": 1, "cy": 2})")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("a.json: missing field 'fy'")));
  EXPECT_THAT(
      ReadIntrinsics(
          Write("b.yaml", "%YAML:1.0\nimage_width: 640\nimage_height: 480\n")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("missing field 'camera_matrix'")));
  EXPECT_THAT(
      ReadIntrinsics(Write(
          "c.yaml",
          "%YAML:1.0\nimage_width: 640\nK: [1, 0, 1, 0, 1, 1, 0, 0, 1]\n")),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("missing field 'image_height'")));
  EXPECT_THAT(
      ReadIntrinsics(
          Write("d.xml", "<rgb><focal_length_x>525</focal_length_x></rgb>"),
          {.width = 640, .height = 480}),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("missing field 'rgb/focal_length_y'")));
  EXPECT_THAT(ReadIntrinsics((dir_ / "none.json").string()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("none.json")));
}

TEST_F(IntrinsicsIoTest, BadValuesAreRejected) {
  EXPECT_THAT(
      ReadIntrinsics(Write(
          "f.json",
          R"({"width": 640, "height": 480, "fx": 0, "fy": 525, "cx": 1, "cy": 2})")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("fx")));
  EXPECT_THAT(
      ReadIntrinsics(Write(
          "n.json",
          R"({"width": 640, "height": 480, "fx": -3, "fy": 525, "cx": 1, "cy": 2})")),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("fx")));
  EXPECT_THAT(
      ParseIntrinsics(
          R"({"width": "640", "height": 480, "fx": 1, "fy": 1, "cx": 1, "cy": 2})"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("field 'width': must be an integer")));
  EXPECT_THAT(
      ParseIntrinsics(
          R"({"width": 640, "height": 480, "fx": 1, "fy": 1, "cx": 1, "cy": 2,
                                  "distortion": [0, 0, 0, 0, 0, 0.5]})"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("only k1 k2 p1 p2 k3")));
  EXPECT_THAT(ParseIntrinsics(R"({"width": 640, )"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("JSON parse error")));
  EXPECT_THAT(ParseIntrinsics("%YAML:1.0\nimage_width: 640\nimage_height: "
                              "480\nK: [1, 0, 1, 0, 1, 1]\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("must be 3x3, has 6 numbers")));
  EXPECT_THAT(ParseIntrinsics("%YAML:1.0\nimage_width: 640\nimage_height: "
                              "480\nK: [1, 0.5, 1, 0, 1, 1, 0, 0, 1]\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("skew")));
  EXPECT_THAT(ParseIntrinsics(
                  "<rgb><focal_length_x>525</"
                  "focal_length_x><focal_length_y>-1</focal_length_y>"
                  "<principal_point_x>1</"
                  "principal_point_x><principal_point_y>1</principal_point_y>"
                  "</rgb><depth></depth>",
                  {.width = 640, .height = 480}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("fy")));
  EXPECT_THAT(ParseIntrinsics(""),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty")));
  EXPECT_THAT(
      WriteIntrinsicsJson((dir_ / "w.json").string(), CameraIntrinsics{}),
      StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
}

// No text format holds a NUL byte; it is refused first, naming its offset (it
// made OpenCV's FileStorage XML parser dereference a null pointer, found by
// fuzzing, when OpenCV still parsed these files).
TEST(ParseIntrinsicsTest, NulByteIsRefusedNamingItsOffset) {
  const std::string text =
      std::string("<?xml version=") + std::string(8, '\0') + "\"1.0\"?>\n";
  EXPECT_THAT(ParseIntrinsics(text),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("a NUL byte at offset 14")));
}

// Texts built to make a parser slow, deep or large get an error at once: a text
// longer than any calibration file, an XML element with many attributes (whose
// parse time grows with their square in tinyxml2), nesting past the parsers'
// depth limits, and a YAML alias of a list inside itself.
TEST(ParseIntrinsicsTest, HostileTextsAreRefused) {
  const std::string attributes = [] {
    std::string s = "<?xml version=\"1.0\"?><opencv_storage><a";
    for (int i = 0; i < 2000; ++i) absl::StrAppend(&s, " b", i, "=\"1\"");
    return s + "/></opencv_storage>";
  }();
  const struct {
    std::string text;
    const char* error;
  } cases[] = {
      {absl::StrCat("image_width: 640\n# ", std::string(100 << 10, 'x'), "\n"),
       "bytes; calibration files are a few KB, at most 65536 are read"},
      {attributes, "XML with 2001 '=' signs (attributes); at most 1000"},
      {absl::StrCat("K: ", std::string(10000, '['), "\n"), "YAML parse error"},
      {absl::StrCat("<?xml version=\"1.0\"?><opencv_storage>",
                    absl::StrJoin(std::vector<std::string>(200, "<a>"), ""),
                    "</opencv_storage>"),
       "XML parse error"},
      {"width: 640\nheight: 480\nK: &k [*k]\n",
       "field 'K': holds a list or map where a number belongs"},
      {absl::StrCat("image_width: 640\n",
                    absl::StrJoin(std::vector<std::string>(70, "---"), "\n")),
       "more than 64 documents after the first"},
  };
  for (const auto& c : cases) {
    EXPECT_THAT(
        ParseIntrinsics(c.text),
        StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(c.error)))
        << c.text.substr(0, 80);
  }
}

// A long key repeated by aliases many times is legal YAML; the fields are
// found in one walk over the entries, and the file parses.
TEST(ParseIntrinsicsTest, ManyAliasKeysAreWalkedOnce) {
  std::string text =
      absl::StrCat("%YAML:1.0\n---\n{a: &a ", std::string(40 << 10, 'x'));
  for (int i = 0; i < 5000; ++i) text += ", *a";
  text += ", width: 640, height: 480, K: [525, 0, 320, 0, 525, 240, 0, 0, 1]}";
  ASSERT_OK_AND_ASSIGN(CameraIntrinsics k, ParseIntrinsics(text));
  EXPECT_EQ(k.width, 640);
  EXPECT_DOUBLE_EQ(k.fx, 525.0);
}

TEST_F(IntrinsicsIoTest, FileLongerThanAnyCalibrationIsNotRead) {
  const std::string path =
      Write("big.yaml", absl::StrCat("# ", std::string(100 << 10, 'x')));
  EXPECT_THAT(ReadIntrinsics(path),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("big.yaml: 102402 bytes; calibration files")));
}

// A file's first name of a field is read and the alternatives are ignored, as
// OpenCV's lookups did; XML text may hold comments and CDATA; integers are
// decimal; a grabber XML needs no data folder to be read.
TEST(ParseIntrinsicsTest, AlternativesCommentsCdataAndGrabberText) {
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics yaml,
      ParseIntrinsics("image_width: 0640\nimage_height: 480\nwidth: full\n"
                      "camera_matrix: [525, 0, 320, 0, 525, 240, 0, 0, 1]\n"
                      "K: camera\n"));
  EXPECT_EQ(yaml.width, 640);
  EXPECT_DOUBLE_EQ(yaml.fx, 525.0);
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics xml,
      ParseIntrinsics(
          "<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
          "<height>480</height><K><![CDATA[525 0 320 0 525 240 0 0 1]]></K>"
          "<D>0.1 -0.2 <!-- p1 p2 follow --> 0.01 0.02 "
          "0</D></opencv_storage>"));
  EXPECT_DOUBLE_EQ(xml.cy, 240.0);
  // An empty element is absent, as a YAML null is: the next name is read.
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics empty_first,
      ParseIntrinsics("<?xml version=\"1.0\"?><opencv_storage><image_width/>"
                      "<width>640</width><height>480</height>"
                      "<K>525 0 320 0 525 240 0 0 1</K></opencv_storage>"));
  EXPECT_EQ(empty_first.width, 640);
  EXPECT_DOUBLE_EQ(xml.distortion[2], 0.01);
  EXPECT_DOUBLE_EQ(xml.distortion[3], 0.02);
  const char* kGrabber =
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
      "<rgb><focal_length_x>525</focal_length_x><focal_length_y>526"
      "</focal_length_y><principal_point_x>320</principal_point_x>"
      "<principal_point_y>240</principal_point_y></rgb>\n"
      "<depth><focal_length_x>570</focal_length_x><focal_length_y>570"
      "</focal_length_y><principal_point_x>319.5</principal_point_x>"
      "<principal_point_y>239.5</principal_point_y>"
      "<z_multiplication_factor>0.001</z_multiplication_factor></depth>\n";
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics rgb,
      ParseIntrinsics(kGrabber, {.width = 640, .height = 480}));
  EXPECT_DOUBLE_EQ(rgb.fy, 526.0);
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics depth,
      ParseIntrinsics(
          kGrabber,
          {.width = 640, .height = 480, .sensor = IntrinsicsSensor::kDepth}));
  EXPECT_DOUBLE_EQ(depth.fx, 570.0);
  EXPECT_DOUBLE_EQ(depth.cx, 319.5);
}

// The texts on which OpenCV 4.6's FileStorage looped forever or crashed
// (fuzzing; kept in tests/fuzz/regressions/intrinsics/) now reach yaml-cpp and
// tinyxml2, which answer each with an error naming what is wrong: a YAML text
// that is no mapping or lacks the fields, an XML text cut inside a tag.
TEST(ParseIntrinsicsTest, TextsThatBrokeOpenCvsParsersGetAClearError) {
  const struct {
    const char* text;
    const char* error;
  } cases[] = {
      {"%YAML:1.0\n h: 6\nm #--\nx", "holds more than one document"},
      {"%YAML:1.0\n h:6\nm#--\n]", "top level is not a mapping"},
      {"%YAML:1.0\n---\n  image_width: 640\n image_height: 480\n",
       "holds more than one document"},
      // yaml-cpp's LoadAll looped forever on a stray ',' after a document.
      {",", "top level is not a mapping"},
      {"image_width: 640\n...\n,", "more than 64 documents after the first"},
      {"%YAML:1.0\n---ight: 12\nc, -0.8, 0.ge_height: 12\nc, -0.8, 0., : "
       "[ 0.1 ]\n",
       "missing field 'image_width'"},
      {"...x\n", "top level is not a mapping"},
      {"%YAML:1.0\nimage_width: [640\n", "YAML parse error"},
      {"<?xml version=", "XML parse error"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage>\n<a b=\n",
       "XML parse error: Error=XML_ERROR_PARSING_ATTRIBUTE"},
      {"<?xml version=\"1.0\"?><opencv_storage><a type_id=  ",
       "XML parse error"},
      {"<?xml version=\"1.0\"?><calibration/>", "no <opencv_storage> root"},
  };
  for (const auto& c : cases) {
    EXPECT_THAT(
        ParseIntrinsics(c.text),
        StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(c.error)))
        << c.text;
  }
}

// Indented root mappings, document markers before a space, XML with a
// trailing blank line and a file starting with a UTF-8 byte order mark are all
// well-formed and parse.
TEST(ParseIntrinsicsTest, WellFormedVariantsParse) {
  for (const char* text : {
           "\xEF\xBB\xBF<?xml version=\"1.0\"?>\n<opencv_storage>\n"
           "<image_width>640</image_width><image_height>480</image_height>\n"
           "<K>525 0 320 0 525 240 0 0 1</K></opencv_storage>\n",
           "\xEF\xBB\xBFimage_width: 640\nimage_height: 480\n"
           "K: [525, 0, 320, 0, 525, 240, 0, 0, 1]\n",
           "%YAML:1.0\n---\n# a comment\n image_width: 640\n image_height: "
           "480\n camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   "
           "dt: d\n   data: [ 525., 0., 320., 0., 525., 240.,\n     0., 0., "
           "1. ]\n",
           "%YAML:1.0\n--- \nimage_width: 640\nimage_height: 480\n"
           "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
           "   data: [ 525., 0., 320., 0., 525., 240., 0., 0., 1. ]\n",
           "<?xml version=\"1.0\"?>\n<opencv_storage>\n"
           "<image_width>640</image_width><image_height>480</image_height>\n"
           "<camera_matrix type_id=\"opencv-matrix\"><rows>3</rows><cols>3</"
           "cols><dt>d</dt><data>525. 0. 320. 0. 525. 240. 0. 0. 1.</data>"
           "</camera_matrix>\n</opencv_storage>\n\n",
       }) {
    const absl::StatusOr<CameraIntrinsics> k = ParseIntrinsics(text);
    ASSERT_TRUE(k.ok()) << k.status() << "\n" << text;
    EXPECT_EQ(k->width, 640);
    EXPECT_EQ(k->height, 480);
    EXPECT_DOUBLE_EQ(k->fx, 525.0);
    EXPECT_DOUBLE_EQ(k->cy, 240.0);
  }
}

// OpenCV XML writes a list of lists as <_> items, and ROS camera_info YAML a
// matrix as {rows, cols, data}; nested YAML rows are read row-major.
TEST(ParseIntrinsicsTest, ListForms) {
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics xml,
      ParseIntrinsics("<?xml version=\"1.0\"?><opencv_storage>"
                      "<width>640</width><height>480</height>"
                      "<K><_>525 0 319.5</_><_>0 525 239.5</_><_>0 0 1</_></K>"
                      "<D>0.1 -0.2 0 0 0.05</D></opencv_storage>"));
  EXPECT_DOUBLE_EQ(xml.cx, 319.5);
  EXPECT_DOUBLE_EQ(xml.distortion[1], -0.2);
  EXPECT_DOUBLE_EQ(xml.distortion[4], 0.05);
  ASSERT_OK_AND_ASSIGN(
      CameraIntrinsics ros,
      ParseIntrinsics(
          "image_width: 640\nimage_height: 480\ncamera_matrix:\n"
          "  rows: 3\n  cols: 3\n  data: [[525, 0, 319.5], [0, 525, "
          "239.5], [0, 0, 1]]\n"
          "distortion_coefficients:\n  rows: 1\n  cols: 5\n"
          "  data: [0.1, -0.2, 0, 0, 0.05]\n"));
  ExpectSame(ros, xml);
}

// Field values that are not what intrinsics need are named: a fractional
// size, a word where a number belongs, a matrix map without data, and a list
// that an alias repeats past any camera model's length.
TEST(ParseIntrinsicsTest, MalformedFieldValuesAreNamed) {
  const char* kK = "K: [525, 0, 319.5, 0, 525, 239.5, 0, 0, 1]\n";
  const struct {
    std::string text;
    const char* error;
  } cases[] = {
      {absl::StrCat("width: 640.5\nheight: 480\n", kK),
       "field 'width': must be an integer, got '640.5'"},
      {"width: 640\nheight: 480\nK: [525, 0, x, 0, 525, 239.5, 0, 0, 1]\n",
       "field 'K': 'x' is not a number"},
      {"width: 640\nheight: 480\nK: [525, 0, [1], 0, 525, 239.5, 0, 0, 1]\n",
       "field 'K': mixes numbers and rows"},
      {"width: 640\nheight: 480\nK: [525, 0, {a: 1}, 0, 525, 239.5, 0, 0, 1]\n",
       "field 'K': holds a list or map where a number belongs"},
      {absl::StrCat("width: \"640\"\nheight: 480\n", kK),
       "field 'width': holds the string '640' where a number belongs"},
      {"width: 640\nheight: 480\nK: [525, 0, '320', 0, 525, 240, 0, 0, 1]\n",
       "field 'K': holds the string '320' where a number belongs"},
      {absl::StrCat("width: !!str 640\nheight: 480\n", kK),
       "holds the string '640'"},
      {absl::StrCat("width: 99999999999\nheight: 480\n", kK),
       "field 'width': must be an integer, got '99999999999'"},
      {absl::StrCat("width: 640\nheight: 480\nwidth: 320\n", kK),
       "field 'width': appears twice"},
      {"width: 640\nheight: 480\n"
       "K: [[525, 0, 320, 0], [525, 240], [0, 0, 1]]\n",
       "field 'K': has rows of different lengths"},
      {"width: 640\nheight: 480\nK: !!opencv-matrix\n  rows: 3\n  cols: 4\n"
       "  dt: d\n  data: [525, 0, 320, 0, 525, 240, 0, 0, 1]\n",
       "field 'K': is 3x4 but its data holds 9 numbers"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K type_id=\"opencv-matrix\"><rows>2</rows>"
       "<cols>3</cols><dt>d</dt><data>525 0 320 0 525 240 0 0 1</data></K>"
       "</opencv_storage>",
       "field 'K': is 2x3 but its data holds 9 numbers"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K><_>525 0 320</_><_>0 525</_><_>240 0 0 1</_>"
       "</K></opencv_storage>",
       "field 'K': has <_> items of different lengths"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<width>320</width><height>480</height></opencv_storage>",
       "field 'width': appears twice"},
      {"width: 640\nheight: 480\nK: [525, .nan, 320, 0, 525, 240, 0, 0, 1]\n",
       "field 'K': entry 1 is not finite"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K>525 0 320 0 525 240 0 0 nan</K>"
       "</opencv_storage>",
       "field 'K': entry 8 is not finite"},
      {absl::StrCat("<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
                    "<height>480</height><K>525 0 320 0 525 240 0 0 1</K><D>",
                    absl::StrJoin(std::vector<int>(70, 0), " "),
                    "</D></opencv_storage>"),
       "field 'D': holds more than 64 numbers"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K>525 0 320 0 525 240 0 0 1</K>"
       "<D>0.1<_>0.2</_></D></opencv_storage>",
       "field 'D': mixes numbers and <_> items"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K><data>525 0 320 <x/>0 525 240 0 0 1</data></K>"
       "</opencv_storage>",
       "field 'K': <x> inside text"},
      {absl::StrCat("width: 640\nheight: 480\nK: [", std::string(60, '7'),
                    "x, 0, 320, 0, 525, 240, 0, 0, 1]\n"),
       "field 'K': '7777777777777777777777777777777777777777...' is not a "
       "number"},
      {"width: 640\nheight: 480\nK: {rows: 3, cols: 3}\n",
       "field 'K': a matrix map needs a 'data' list"},
      {"width: 640\nheight: 480\nfx: 525\nfy: [525]\ncx: 1\ncy: 1\n",
       "field 'fy': must be a number"},
      {absl::StrCat("width: 640\nheight: 480\n", kK,
                    "r: &r [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n"
                    "D: [*r, *r, *r, *r, *r, *r, *r, *r]\n"),
       "field 'D': holds more than 64 numbers"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K>525 0 319.5 0 525 two 0 0 1</K>"
       "</opencv_storage>",
       "field 'K': 'two' is not a number"},
      {"<?xml version=\"1.0\"?><opencv_storage><width>640</width>"
       "<height>480</height><K><row>525 0 319.5</row></K></opencv_storage>",
       "field 'K': must be a matrix or a list of numbers"},
  };
  for (const auto& c : cases) {
    EXPECT_THAT(
        ParseIntrinsics(c.text),
        StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(c.error)))
        << c.text;
  }
}

}  // namespace
}  // namespace discern::io
