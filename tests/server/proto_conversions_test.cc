// Tests of server/proto_conversions and server/status_conversions: every wire
// <-> core conversion both ways, and the validation of what clients send, with
// the field named in the error.

#include "server/proto_conversions.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "core/io/image_io.h"
#include "core/synth/scene_generator.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/status_conversions.h"
#include "tests/testing/status_matchers.h"

namespace discern::server {
namespace {

using ::discern::testing::IsOk;
using ::discern::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

const synth::SyntheticScene& Scene() {
  static const synth::SyntheticScene* scene = [] {
    absl::StatusOr<synth::SyntheticScene> s = synth::GenerateScene({.seed = 5});
    return s.ok() ? new synth::SyntheticScene(*std::move(s)) : nullptr;
  }();
  return *scene;
}

v1::Frame SmallFrame(int w = 4, int h = 3) {
  v1::Frame f;
  f.set_frame_id("f1");
  f.set_timestamp_ns(123);
  v1::RawImage* raw = f.mutable_color()->mutable_raw();
  raw->set_width(w);
  raw->set_height(h);
  raw->set_format(v1::PIXEL_FORMAT_RGB8);
  std::string data(w * h * 3, '\0');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>(i);
  raw->set_data(data);
  v1::CameraIntrinsics* k = f.mutable_color_intrinsics();
  k->set_width(w);
  k->set_height(h);
  k->set_fx(10);
  k->set_fy(10);
  k->set_cx((w - 1) / 2.0);
  k->set_cy((h - 1) / 2.0);
  return f;
}

void AddDepthU16(v1::Frame* f, const std::vector<uint16_t>& values,
                 double units) {
  const v1::CameraIntrinsics& c = f->color_intrinsics();
  *f->mutable_range_intrinsics() = c;
  v1::RawDepth* d = f->mutable_range()->mutable_raw_depth();
  d->set_width(c.width());
  d->set_height(c.height());
  d->set_format(v1::DEPTH_FORMAT_UINT16);
  d->set_units_per_metre(units);
  d->set_data(std::string(reinterpret_cast<const char*>(values.data()),
                          values.size() * 2));
}

void AddDepthF32(v1::Frame* f, const std::vector<float>& values) {
  const v1::CameraIntrinsics& c = f->color_intrinsics();
  *f->mutable_range_intrinsics() = c;
  v1::RawDepth* d = f->mutable_range()->mutable_raw_depth();
  d->set_width(c.width());
  d->set_height(c.height());
  d->set_format(v1::DEPTH_FORMAT_FLOAT32);
  d->set_data(std::string(reinterpret_cast<const char*>(values.data()),
                          values.size() * 4));
}

// --- Frames
// ----------------------------------------------------------------------------------------------------

TEST(FrameFromProto, SyntheticFrameRoundTripsBitForBit) {
  ASSERT_NE(&Scene(), nullptr);
  const RgbdFrame& in = Scene().frame;
  v1::Frame proto;
  ASSERT_OK(FrameToProto(in, &proto));
  ASSERT_OK_AND_ASSIGN(RgbdFrame out, FrameFromProto(proto));
  EXPECT_EQ(out.frame_id, in.frame_id);
  EXPECT_EQ(out.timestamp_ns, in.timestamp_ns);
  EXPECT_EQ(cv::norm(out.color, in.color, cv::NORM_INF), 0.0);
  ASSERT_EQ(out.range_kind, RangeKind::kDepthImage);
  EXPECT_EQ(cv::norm(out.depth, in.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(out.color_intrinsics.fx, in.color_intrinsics.fx);
  EXPECT_EQ(out.range_intrinsics.cy, in.range_intrinsics.cy);
  EXPECT_TRUE(out.range_to_color.isApprox(in.range_to_color));
}

TEST(FrameFromProto, RawColourHonoursStrideAndFormat) {
  v1::Frame f = SmallFrame(2, 2);
  v1::RawImage* raw = f.mutable_color()->mutable_raw();
  raw->set_format(v1::PIXEL_FORMAT_BGR8);
  raw->set_stride_bytes(8);  // 6 bytes of pixels + 2 of padding per row
  raw->set_data(
      std::string("\x01\x02\x03\x04\x05\x06PP\x07\x08\x09\x0a\x0b\x0c", 14));
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  EXPECT_EQ(frame.color_format, ColorFormat::kBgr8);
  EXPECT_EQ(frame.color.at<cv::Vec3b>(1, 0), cv::Vec3b(7, 8, 9));
  EXPECT_EQ(frame.color.at<cv::Vec3b>(0, 1), cv::Vec3b(4, 5, 6));
}

TEST(FrameFromProto, ShortColourDataIsRejectedNamingTheField) {
  v1::Frame f = SmallFrame();
  f.mutable_color()->mutable_raw()->mutable_data()->resize(10);
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.color.raw.data: holds 10 bytes")));
}

TEST(FrameFromProto, StrideBelowRowIsRejected) {
  v1::Frame f = SmallFrame();
  f.mutable_color()->mutable_raw()->set_stride_bytes(5);
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("stride_bytes")));
}

TEST(FrameFromProto, MissingColourAndUnknownFormatAreRejected) {
  v1::Frame f = SmallFrame();
  f.clear_color();
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("frame.color")));
  f = SmallFrame();
  f.mutable_color()->mutable_raw()->set_format(v1::PIXEL_FORMAT_UNSPECIFIED);
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("frame.color.raw.format")));
}

TEST(FrameFromProto, EncodedPngColourDecodesThroughCoreIo) {
  cv::Mat rgb(3, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  rgb.at<cv::Vec3b>(1, 2) = cv::Vec3b(200, 100, 50);
  ASSERT_OK_AND_ASSIGN(std::string png, io::EncodePng(rgb));
  v1::Frame f = SmallFrame();
  f.mutable_color()->mutable_encoded()->set_data(png);
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  EXPECT_EQ(frame.color_format, ColorFormat::kRgb8);
  EXPECT_EQ(frame.color.at<cv::Vec3b>(1, 2), cv::Vec3b(200, 100, 50));
  f.mutable_color()->mutable_encoded()->set_data(
      png.substr(0, png.size() - 10));
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.color.encoded.data")));
}

// A frame without intrinsics gets them from its image's size (a 60-degree
// horizontal field of view, the centre in the middle), with a warning; a
// depth image of the colour image's size takes the colour intrinsics, another
// size its own derived ones.
TEST(FrameFromProto, MissingIntrinsicsAreDerivedFromTheImageSizeWithAWarning) {
  v1::Frame f = SmallFrame(800, 640);
  f.clear_color_intrinsics();
  std::vector<std::string> warnings;
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f, "frame", &warnings));
  EXPECT_EQ(frame.color_intrinsics.width, 800);
  EXPECT_EQ(frame.color_intrinsics.height, 640);
  // fx = 400 / tan(30 degrees).
  EXPECT_NEAR(frame.color_intrinsics.fx, 692.82, 0.01);
  EXPECT_EQ(frame.color_intrinsics.fy, frame.color_intrinsics.fx);
  EXPECT_EQ(frame.color_intrinsics.cx, 399.5);
  EXPECT_EQ(frame.color_intrinsics.cy, 319.5);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0],
              HasSubstr("frame.color_intrinsics: missing; derived from the "
                        "800x640 image with a 60-degree horizontal field of "
                        "view (fx = fy = 692.8"));

  // Registered depth (the colour size): the colour intrinsics.
  v1::Frame d = SmallFrame(8, 6);
  AddDepthF32(&d, std::vector<float>(48, 1.0f));
  d.clear_color_intrinsics();
  d.clear_range_intrinsics();
  warnings.clear();
  ASSERT_OK_AND_ASSIGN(frame, FrameFromProto(d, "frame", &warnings));
  EXPECT_EQ(frame.range_intrinsics.fx, frame.color_intrinsics.fx);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_THAT(warnings[1], HasSubstr("frame.range_intrinsics: missing; the "
                                     "depth image has the colour image's"));

  // An encoded image's size comes from its header.
  v1::Frame png = SmallFrame(8, 6);
  ASSERT_OK_AND_ASSIGN(
      std::string bytes,
      io::EncodePng(cv::Mat(6, 8, CV_8UC3, cv::Scalar(1, 2, 3))));
  png.mutable_color()->mutable_encoded()->set_data(bytes);
  png.clear_color_intrinsics();
  warnings.clear();
  ASSERT_OK_AND_ASSIGN(frame, FrameFromProto(png, "frame", &warnings));
  EXPECT_EQ(frame.color_intrinsics.width, 8);
  EXPECT_EQ(warnings.size(), 1u);
}

TEST(FrameFromProto, BadIntrinsicsAreRejectedNamingTheField) {
  v1::Frame f = SmallFrame();
  f.mutable_color_intrinsics()->set_fx(0);
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.color_intrinsics.fx")));
  f = SmallFrame();
  f.mutable_color_intrinsics()->set_fy(
      std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.color_intrinsics.fy")));
  f = SmallFrame();
  f.mutable_color_intrinsics()->set_cx(std::numeric_limits<double>::infinity());
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("frame.color_intrinsics")));
  f = SmallFrame();
  f.mutable_color_intrinsics()->set_width(5);
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("differs from the colour")));
  f = SmallFrame();
  for (int i = 0; i < 6; ++i) f.mutable_color_intrinsics()->add_distortion(0.0);
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("distortion")));
}

TEST(FrameFromProto, Uint16DepthIsScaledToMetres) {
  v1::Frame f = SmallFrame(2, 1);
  AddDepthU16(&f, {1500, 0}, 1000.0);
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  ASSERT_EQ(frame.range_kind, RangeKind::kDepthImage);
  EXPECT_FLOAT_EQ(frame.depth.at<float>(0, 0), 1.5f);
  EXPECT_EQ(frame.depth.at<float>(0, 1), 0.0f);
  AddDepthU16(&f, {5000, 0}, 0.0);  // 0 = the format's default, millimetres
  ASSERT_OK_AND_ASSIGN(frame, FrameFromProto(f));
  EXPECT_FLOAT_EQ(frame.depth.at<float>(0, 0), 5.0f);
}

TEST(FrameFromProto, FloatDepthNanIsNoReadingButInfAndNegativeAreRejected) {
  v1::Frame f = SmallFrame(2, 1);
  AddDepthF32(&f, {std::numeric_limits<float>::quiet_NaN(), 0.75f});
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  EXPECT_EQ(frame.depth.at<float>(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(frame.depth.at<float>(0, 1), 0.75f);
  AddDepthF32(&f, {std::numeric_limits<float>::infinity(), 0.75f});
  EXPECT_THAT(
      FrameFromProto(f),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("frame.range.raw_depth.data: depth at (0, 0)")));
  AddDepthF32(&f, {1.0f, -0.5f});
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("depth at (1, 0)")));
}

TEST(FrameFromProto, DepthNeedsRangeIntrinsicsOfItsSize) {
  v1::Frame f = SmallFrame(2, 1);
  AddDepthU16(&f, {1000, 1000}, 1000.0);
  f.mutable_range_intrinsics()->set_width(3);
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.range_intrinsics: size 3x1 differs "
                                 "from the depth image's 2x1")));
  AddDepthU16(&f, {1000, 1000}, 1000.0);
  f.mutable_range()->mutable_raw_depth()->mutable_data()->resize(2);
  EXPECT_THAT(FrameFromProto(f),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frame.range.raw_depth.data")));
  AddDepthU16(&f, {1000, 1000}, -3.0);
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("units_per_metre")));
}

TEST(FrameFromProto, DepthPngDecodesThroughCoreIo) {
  cv::Mat depth(3, 4, CV_32FC1, cv::Scalar(1.25f));
  ASSERT_OK_AND_ASSIGN(std::string png, io::EncodeDepthPng(depth, 5000.0));
  v1::Frame f = SmallFrame();
  *f.mutable_range_intrinsics() = f.color_intrinsics();
  f.mutable_range()->mutable_depth_png()->set_png(png);
  f.mutable_range()->mutable_depth_png()->set_units_per_metre(5000.0);
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  EXPECT_FLOAT_EQ(frame.depth.at<float>(2, 3), 1.25f);
}

std::string PackPoints(const std::vector<std::array<float, 3>>& points) {
  std::string out(points.size() * 12, '\0');
  std::memcpy(out.data(), points.data(), out.size());
  return out;
}

TEST(FrameFromProto, PointSetsOrganizedOrNotWithColours) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  v1::Frame f = SmallFrame(2, 2);
  v1::PointSet* p = f.mutable_range()->mutable_points();
  p->set_xyz(
      PackPoints({{0, 0, 1}, {0.1f, 0, 1}, {nan, nan, nan}, {0.1f, 0.1f, 1}}));
  p->set_width(2);
  p->set_height(2);
  p->set_rgb(
      std::string("\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x0c", 12));
  ASSERT_OK_AND_ASSIGN(RgbdFrame frame, FrameFromProto(f));
  ASSERT_EQ(frame.range_kind, RangeKind::kPoints);
  EXPECT_TRUE(frame.points.IsOrganized());
  EXPECT_EQ(frame.points.CountValid(), 3u);
  EXPECT_EQ(frame.points.colors[3], (Rgb8{10, 11, 12}));
  p->set_height(0);
  ASSERT_OK_AND_ASSIGN(frame, FrameFromProto(f));
  EXPECT_FALSE(frame.points.IsOrganized());
  EXPECT_EQ(frame.points.size(), 4u);
}

TEST(FrameFromProto, BadPointSetsAreRejectedNamingTheField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  v1::Frame f = SmallFrame(2, 2);
  v1::PointSet* p = f.mutable_range()->mutable_points();
  p->set_xyz(std::string(13, '\0'));
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("frame.range.points.xyz")));
  p->set_xyz(PackPoints({{0, 0, 1}, {nan, 0, 1}}));
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("point 1")));
  p->set_xyz(PackPoints({{0, 0, 1}, {0, 0, 1}, {0, 0, 1}}));
  p->set_width(2);
  p->set_height(2);
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("organized size 2x2")));
  p->set_height(1);
  p->set_rgb("xy");
  EXPECT_THAT(FrameFromProto(f), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("frame.range.points.rgb")));
}

// --- Transforms
// ------------------------------------------------------------------------------------------------

TEST(TransformFromProto, UnsetIsIdentityAndBothFormsAgree) {
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d id,
                       TransformFromProto(v1::RigidTransform(), "t"));
  EXPECT_TRUE(id.isApprox(Eigen::Isometry3d::Identity()));
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  t.pretranslate(Eigen::Vector3d(-0.06, -0.01, 0.0));
  v1::RigidTransform m;
  TransformToProto(t, &m);
  ASSERT_EQ(m.matrix().values_size(), 16);
  v1::RigidTransform rt;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      rt.mutable_rotation_translation()->add_rotation(t.linear()(r, c));
    rt.mutable_rotation_translation()->add_translation_m(t.translation()(r));
  }
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d a, TransformFromProto(m, "t"));
  ASSERT_OK_AND_ASSIGN(Eigen::Isometry3d b, TransformFromProto(rt, "t"));
  EXPECT_TRUE(a.isApprox(t, 1e-12));
  EXPECT_TRUE(b.isApprox(t, 1e-12));
}

TEST(TransformFromProto, RejectsWrongCountsSingularNonRigidAndNonFinite) {
  v1::RigidTransform m;
  for (int i = 0; i < 15; ++i) m.mutable_matrix()->add_values(0);
  EXPECT_THAT(
      TransformFromProto(m, "frame.range_to_color"),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("frame.range_to_color.matrix.values: 15 values")));
  m.mutable_matrix()->add_values(1);  // 16 values, rotation all zero
  EXPECT_THAT(
      TransformFromProto(m, "t"),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("singular")));
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  TransformToProto(scaled, &m);
  EXPECT_EQ(TransformFromProto(m, "t").status().code(),
            absl::StatusCode::kInvalidArgument);
  TransformToProto(Eigen::Isometry3d::Identity(), &m);
  m.mutable_matrix()->set_values(3, std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(TransformFromProto(m, "t"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("NaN")));
  TransformToProto(Eigen::Isometry3d::Identity(), &m);
  m.mutable_matrix()->set_values(12, 0.5);
  EXPECT_THAT(
      TransformFromProto(m, "t"),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("last row")));
  v1::RigidTransform rt;
  rt.mutable_rotation_translation()->add_rotation(1);
  EXPECT_THAT(
      TransformFromProto(rt, "t"),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rotation")));
}

// --- Run-length masks
// ------------------------------------------------------------------------------------------

TEST(MaskToRle, MatchesCocoColumnMajorCountsStartingWithZeros) {
  // 3 rows x 2 columns; inside: (x=0,y=1), (x=1,y=1), (x=1,y=2). Column-major:
  // 0 1 0 | 0 1 1.
  cv::Mat full(3, 2, CV_8UC1, cv::Scalar(0));
  full.at<uint8_t>(1, 0) = 255;
  full.at<uint8_t>(1, 1) = 255;
  full.at<uint8_t>(2, 1) = 255;
  PixelBox box;
  cv::Mat cropped;
  CropMask(full, &box, &cropped);
  EXPECT_EQ(box.x_min, 0);
  EXPECT_EQ(box.y_min, 1);
  EXPECT_EQ(box.x_max, 1);
  EXPECT_EQ(box.y_max, 2);
  const v1::RunLengthMask rle = MaskToRle(cropped, box, 2, 3);
  EXPECT_EQ(rle.height(), 3u);
  EXPECT_EQ(rle.width(), 2u);
  EXPECT_THAT(rle.counts(), ElementsAre(1, 1, 2, 2));
  ASSERT_OK_AND_ASSIGN(cv::Mat back, RleToMask(rle, "mask"));
  EXPECT_EQ(cv::norm(back, full, cv::NORM_INF), 0.0);
}

TEST(MaskToRle, FirstPixelInsideStartsWithAnEmptyZeroRunAndEmptyMaskIsOneRun) {
  cv::Mat one(1, 1, CV_8UC1, cv::Scalar(255));
  EXPECT_THAT(MaskToRle(one, PixelBox{0, 0, 0, 0}, 2, 3).counts(),
              ElementsAre(0, 1, 5));
  EXPECT_THAT(MaskToRle(cv::Mat(), PixelBox{}, 2, 3).counts(), ElementsAre(6));
}

TEST(RleToMask, RejectsCountsThatDoNotCoverTheImage) {
  v1::RunLengthMask rle;
  rle.set_height(3);
  rle.set_width(2);
  rle.add_counts(1);
  rle.add_counts(2);
  EXPECT_THAT(RleToMask(rle, "images[0].region.mask"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("images[0].region.mask.counts: sum to 3")));
  rle.set_height(0);
  EXPECT_EQ(RleToMask(rle, "m").status().code(),
            absl::StatusCode::kInvalidArgument);
}

// --- Options
// ---------------------------------------------------------------------------------------------------

TEST(OptionsFromProto, EmptyMeansDocumentedDefaults) {
  ASSERT_OK_AND_ASSIGN(pipeline::PipelineOptions o,
                       OptionsFromProto(v1::AnalyzeOptions()));
  ASSERT_EQ(o.pipelines.size(), 1u);
  EXPECT_EQ(o.pipelines[0], pipeline::PipelineKind::kStructureDiscovery);
  EXPECT_FALSE(o.recognition.has_value());
  EXPECT_TRUE(o.include_masks);
  EXPECT_FALSE(o.include_label_image);
  EXPECT_TRUE(o.include_features);
  EXPECT_EQ(o.top_n, 0);
}

TEST(OptionsFromProto, ReadsEveryFieldAndRoundTrips) {
  v1::AnalyzeOptions p;
  p.add_pipelines(v1::PIPELINE_TABLETOP);
  p.add_pipelines(v1::PIPELINE_HOUGH_MEAN_SHIFT);
  p.mutable_recognition()->set_value(false);
  p.set_top_n(7);
  p.mutable_include_masks()->set_value(false);
  p.mutable_include_label_image()->set_value(true);
  p.mutable_include_features()->set_value(false);
  (*p.mutable_parameters())["tabletop.cluster_tolerance_m"] = 0.03;
  ASSERT_OK_AND_ASSIGN(pipeline::PipelineOptions o, OptionsFromProto(p));
  EXPECT_EQ(o.pipelines, (std::vector<pipeline::PipelineKind>{
                             pipeline::PipelineKind::kTabletop,
                             pipeline::PipelineKind::kHoughMeanShift}));
  EXPECT_EQ(o.recognition, std::optional<bool>(false));
  EXPECT_EQ(o.top_n, 7);
  EXPECT_FALSE(o.include_masks);
  EXPECT_TRUE(o.include_label_image);
  EXPECT_FALSE(o.include_features);
  ASSERT_EQ(o.parameters.size(), 1u);
  EXPECT_EQ(o.parameters[0].second, 0.03);
  v1::AnalyzeOptions back;
  OptionsToProto(o, &back);
  ASSERT_OK_AND_ASSIGN(pipeline::PipelineOptions again, OptionsFromProto(back));
  EXPECT_EQ(again.pipelines, o.pipelines);
  EXPECT_EQ(again.recognition, o.recognition);
  EXPECT_EQ(again.top_n, o.top_n);
  EXPECT_EQ(again.include_label_image, o.include_label_image);
  EXPECT_EQ(again.parameters, o.parameters);
}

TEST(OptionsFromProto, RejectsUnknownPipelinesAndParametersNamingThem) {
  v1::AnalyzeOptions p;
  p.add_pipelines(static_cast<v1::Pipeline>(42));
  EXPECT_THAT(OptionsFromProto(p), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("options.pipelines[0]")));
  p.clear_pipelines();
  (*p.mutable_parameters())["structure.nope"] = 1;
  EXPECT_THAT(OptionsFromProto(p), StatusIs(absl::StatusCode::kInvalidArgument,
                                            HasSubstr("structure.nope")));
}

// --- Results
// ---------------------------------------------------------------------------------------------------

pipeline::SceneResult SampleScene() {
  pipeline::SceneResult s;
  s.frame_id = "r1";
  s.timestamp_ns = 99;
  s.image_width = 6;
  s.image_height = 4;
  Structure a;
  a.rank = 0;
  a.score = -1.5;
  a.modality = Modality::kTabletop;
  a.features = {{"appearance", 0.25}, {"size", 2.0}};
  a.box = PixelBox{1, 1, 2, 2};
  a.mask = cv::Mat(2, 2, CV_8UC1, cv::Scalar(255));
  a.mask.at<uint8_t>(0, 0) = 0;
  a.pixel_count = 3;
  a.point_count = 3;
  a.centroid = {0.1f, 0.2f, 0.9f};
  a.box3d.extent = {0.1f, 0.05f, 0.02f};
  a.detection = 0;
  s.structures.push_back(a);
  s.structure_pipelines.push_back(pipeline::PipelineKind::kTabletop);
  Plane plane;
  plane.coefficients = {0, -1, 0, 0.5f};
  plane.inlier_count = 1000;
  plane.role = PlaneRole::kSupport;
  plane.outline = {{0, 0}, {5, 0}, {5, 3}};
  s.planes.push_back(plane);
  s.plane_pipelines.push_back(pipeline::PipelineKind::kTabletop);
  Detection d;
  d.label = "mug";
  d.model_id = 7;
  d.confidence = 0.8;
  d.inlier_count = 25;
  d.quad = {{1, 1}, {2, 1}, {2, 2}, {1, 2}};
  d.box = PixelBox{1, 1, 2, 2};
  d.structure = 0;
  s.detections.push_back(d);
  s.labels = LabelImage(4, 6, CV_32SC1, cv::Scalar(-1));
  s.labels.at<int32_t>(1, 2) = 0;
  s.timings = {{"tabletop", 3.5}, {"total", 4.0}};
  s.warnings = {"careful"};
  return s;
}

TEST(SceneResultToProto, CarriesEverythingAndRoundTrips) {
  const pipeline::SceneResult in = SampleScene();
  v1::AnalyzeResult proto;
  ASSERT_OK(SceneResultToProto(in, &proto));
  EXPECT_EQ(proto.frame_id(), "r1");
  ASSERT_EQ(proto.structures_size(), 1);
  const v1::Structure& s = proto.structures(0);
  EXPECT_EQ(s.pipeline(), v1::PIPELINE_TABLETOP);
  EXPECT_EQ(s.modality(), v1::MODALITY_TABLETOP);
  EXPECT_EQ(s.label(), "mug");
  EXPECT_EQ(s.detection_index(), 0);
  EXPECT_EQ(s.features().at("size"), 2.0);
  EXPECT_EQ(s.mask().height(), 4u);
  EXPECT_EQ(s.box_3d().axes_size(), 3);
  // Column-major over 4 rows: x=0 none; x=1: (1,1) is outside, (1,2) inside;
  // x=2: rows 1 and 2 inside.
  EXPECT_THAT(s.mask().counts(), ElementsAre(6, 1, 2, 2, 13));
  EXPECT_EQ(proto.detections(0).structure_index(), 0);
  EXPECT_EQ(proto.planes(0).role(), v1::PLANE_ROLE_SUPPORT);
  EXPECT_FALSE(proto.label_image_png().empty());
  ASSERT_OK_AND_ASSIGN(pipeline::SceneResult out, SceneResultFromProto(proto));
  ASSERT_EQ(out.structures.size(), 1u);
  EXPECT_EQ(out.structures[0].box.x_min, 1);
  EXPECT_EQ(
      cv::norm(out.structures[0].mask, in.structures[0].mask, cv::NORM_INF),
      0.0);
  EXPECT_EQ(out.structures[0].features, in.structures[0].features);
  EXPECT_EQ(out.structures[0].detection, 0);
  EXPECT_FLOAT_EQ(out.structures[0].centroid.z(), 0.9f);
  EXPECT_EQ(out.planes[0].inlier_count, 1000);
  EXPECT_EQ(out.detections[0].label, "mug");
  EXPECT_EQ(out.detections[0].quad.size(), 4u);
  EXPECT_EQ(cv::norm(out.labels, in.labels, cv::NORM_INF), 0.0);
  EXPECT_EQ(out.timings.size(), 2u);
  EXPECT_EQ(out.warnings, in.warnings);
}

TEST(LabelImageToPng, IsSixteenBitOnePlusRankWithZeroForNone) {
  LabelImage labels(2, 3, CV_32SC1, cv::Scalar(-1));
  labels.at<int32_t>(0, 1) = 0;
  labels.at<int32_t>(1, 2) = 41;
  ASSERT_OK_AND_ASSIGN(std::string png, LabelImageToPng(labels));
  ASSERT_OK_AND_ASSIGN(cv::Mat raw,
                       io::DecodeDepthImage(png, 1.0));  // raw 16-bit values
  EXPECT_EQ(raw.at<float>(0, 0), 0.0f);
  EXPECT_EQ(raw.at<float>(0, 1), 1.0f);
  EXPECT_EQ(raw.at<float>(1, 2), 42.0f);
  ASSERT_OK_AND_ASSIGN(LabelImage back, LabelImageFromPng(png));
  EXPECT_EQ(cv::norm(back, labels, cv::NORM_INF), 0.0);
}

// --- Models
// ----------------------------------------------------------------------------------------------------

TEST(TrainingImageFromProto, ReadsMaskBoxAndDepthAndRejectsMismatches) {
  v1::TrainingImage t;
  *t.mutable_image() = SmallFrame().color();
  ASSERT_OK_AND_ASSIGN(recognition::TrainingImage plain,
                       TrainingImageFromProto(t, "images[0]"));
  EXPECT_EQ(plain.image.cols, 4);
  EXPECT_FALSE(plain.box.has_value());
  v1::BoundingBox* b = t.mutable_region()->mutable_box();
  b->set_x_min(1);
  b->set_x_max(2);
  b->set_y_max(1);
  ASSERT_OK_AND_ASSIGN(recognition::TrainingImage boxed,
                       TrainingImageFromProto(t, "images[0]"));
  ASSERT_TRUE(boxed.box.has_value());
  EXPECT_EQ(boxed.box->x_max, 2);
  cv::Mat wrong(2, 2, CV_8UC1, cv::Scalar(255));
  *t.mutable_region()->mutable_mask() =
      MaskToRle(wrong, PixelBox{0, 0, 1, 1}, 2, 2);
  EXPECT_THAT(TrainingImageFromProto(t, "images[1]"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("images[1].region.mask: size 2x2")));
  t.clear_region();
  t.mutable_depth()->mutable_raw_depth()->set_width(4);
  t.mutable_depth()->mutable_raw_depth()->set_height(3);
  t.mutable_depth()->mutable_raw_depth()->set_format(v1::DEPTH_FORMAT_UINT16);
  t.mutable_depth()->mutable_raw_depth()->set_data(std::string(24, '\x01'));
  EXPECT_THAT(TrainingImageFromProto(t, "images[2]"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("images[2].intrinsics")));
  *t.mutable_intrinsics() = SmallFrame().color_intrinsics();
  ASSERT_OK_AND_ASSIGN(recognition::TrainingImage with_depth,
                       TrainingImageFromProto(t, "images[2]"));
  EXPECT_EQ(with_depth.depth_m.type(), CV_32FC1);
}

TEST(ModelSummaryToProto, RoundTrips) {
  const store::ModelSummary in{.id = 3,
                               .label = "box",
                               .view_count = 2,
                               .keypoint_count = 400,
                               .created_unix_ms = 17};
  v1::ObjectModel proto;
  ModelSummaryToProto(in, &proto);
  const store::ModelSummary out = ModelSummaryFromProto(proto);
  EXPECT_EQ(out.id, 3);
  EXPECT_EQ(out.label, "box");
  EXPECT_EQ(out.view_count, 2);
  EXPECT_EQ(out.keypoint_count, 400);
  EXPECT_EQ(out.created_unix_ms, 17);
}

// --- Status
// ----------------------------------------------------------------------------------------------------

TEST(StatusConversions, KeepCodeAndMessageBothWays) {
  const absl::Status s = absl::InvalidArgumentError("frame.color: missing");
  const grpc::Status g = ToGrpcStatus(s);
  EXPECT_EQ(g.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(g.error_message(), "frame.color: missing");
  EXPECT_EQ(FromGrpcStatus(g), s);
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  v1::FrameError e;
  ToFrameError(absl::DeadlineExceededError("late"), &e);
  EXPECT_EQ(e.code(), 4);
  EXPECT_EQ(FromFrameError(e), absl::DeadlineExceededError("late"));
  EXPECT_STREQ(GrpcCodeName(8), "RESOURCE_EXHAUSTED");
  EXPECT_STREQ(GrpcCodeName(99), "UNKNOWN");
}

TEST(StatusConversions, LongMessagesAreCutKeepingTheFieldAndTheReason) {
  // A quoted client string over 64 bytes keeps 48 and its length.
  const std::string quoted = ClientErrorMessage(
      absl::StrCat("label \"", std::string(2000, 'a'), "\": already in use"));
  EXPECT_EQ(quoted, absl::StrCat("label \"", std::string(48, 'a'),
                                 "...(2000 bytes)\": already in use"));
  // Unquoted input: the first 300 and last 180 bytes.
  const std::string plain = ClientErrorMessage(absl::StrCat(
      "frame.color: ", std::string(100000, 'x'), " is the reason"));
  EXPECT_LE(plain.size(), kMaxErrorMessageBytes + 40);
  EXPECT_EQ(plain.rfind("frame.color: xxx", 0), 0u);
  EXPECT_THAT(plain, HasSubstr(" bytes cut] ... "));
  EXPECT_THAT(plain, ::testing::EndsWith("xxx is the reason"));
  // Short messages stay, but invalid UTF-8 becomes '?' (FrameError.message is
  // a proto3 string).
  EXPECT_EQ(ClientErrorMessage("ok: fine"), "ok: fine");
  EXPECT_EQ(ClientErrorMessage("bad \xff\xfe byte, \xc3\xa9 kept"),
            "bad ?? byte, \xc3\xa9 kept");
  EXPECT_EQ(ToGrpcStatus(absl::InvalidArgumentError(std::string(5000, 'z')))
                .error_message()
                .size(),
            ClientErrorMessage(std::string(5000, 'z')).size());
}

}  // namespace
}  // namespace discern::server
