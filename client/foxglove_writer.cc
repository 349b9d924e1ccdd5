// File: client/foxglove_writer.cc

#include "client/foxglove_writer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/result_json.h"
#include "core/common/status_macros.h"
#include "foxglove/CameraCalibration.pb.h"
#include "foxglove/ImageAnnotations.pb.h"
#include "foxglove/RawImage.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "google/protobuf/descriptor.pb.h"
#include "opencv2/imgproc.hpp"

namespace discern::client {
namespace {

constexpr char kFrameId[] = "camera";

// The FileDescriptorSet of `d`'s file and everything it imports, imports
// first: what an MCAP "protobuf" schema holds.
std::string DescriptorSet(const google::protobuf::Descriptor* d) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> added;
  std::vector<const google::protobuf::FileDescriptor*> order;
  auto visit = [&](auto&& self,
                   const google::protobuf::FileDescriptor* f) -> void {
    if (!added.insert(f->name()).second) return;
    for (int i = 0; i < f->dependency_count(); ++i)
      self(self, f->dependency(i));
    order.push_back(f);
  };
  visit(visit, d->file());
  for (const google::protobuf::FileDescriptor* f : order)
    f->CopyTo(set.add_file());
  return set.SerializeAsString();
}

void SetTime(google::protobuf::Timestamp* t, int64_t ns) {
  ns = std::max<int64_t>(ns, 0);
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

struct Rgba {
  double r, g, b, a;
};

Rgba RoleColor(StructureRole role, double alpha = 1.0) {
  switch (role) {
    case StructureRole::kObject:
      return {0.20, 0.85, 0.30, alpha};
    case StructureRole::kSupport:
      return {0.25, 0.45, 1.00, alpha};
    case StructureRole::kBackground:
      return {0.60, 0.60, 0.60, alpha};
    case StructureRole::kUnknown:
      break;
  }
  return {1.00, 0.60, 0.10, alpha};
}

Rgba PlaneColor(PlaneRole role, double alpha = 1.0) {
  return RoleColor(role == PlaneRole::kSupport      ? StructureRole::kSupport
                   : role == PlaneRole::kBackground ? StructureRole::kBackground
                                                    : StructureRole::kUnknown,
                   alpha);
}

void SetColor(foxglove::Color* c, const Rgba& v) {
  c->set_r(v.r);
  c->set_g(v.g);
  c->set_b(v.b);
  c->set_a(v.a);
}

foxglove::PointsAnnotation* Polygon(foxglove::ImageAnnotations* a, int64_t ns,
                                    const Rgba& outline, double thickness) {
  foxglove::PointsAnnotation* p = a->add_points();
  SetTime(p->mutable_timestamp(), ns);
  p->set_type(foxglove::PointsAnnotation::LINE_LOOP);
  SetColor(p->mutable_outline_color(), outline);
  p->set_thickness(thickness);
  return p;
}

void AddPoint(foxglove::PointsAnnotation* p, double x, double y) {
  foxglove::Point2* q = p->add_points();
  q->set_x(x);
  q->set_y(y);
}

std::string StructureText(const FrameResult& r, const Structure& s) {
  std::string label = StructureLabel(r, s);
  return absl::StrCat("#", s.rank, " ", StructureRoleName(s.role),
                      label.empty() ? "" : " ", label);
}

foxglove::ImageAnnotations Annotations(const FrameResult& r, int64_t ns) {
  foxglove::ImageAnnotations a;
  // Image coordinates put (0, 0) at the top-left corner of the top-left pixel:
  // pixel (x, y) spans [x, x + 1) x [y, y + 1).
  for (const Plane& p : r.planes) {
    if (p.outline.size() < 3) continue;
    foxglove::PointsAnnotation* poly = Polygon(&a, ns, PlaneColor(p.role), 2.0);
    for (const Eigen::Vector2f& q : p.outline)
      AddPoint(poly, q.x() + 0.5, q.y() + 0.5);
  }
  for (const Structure& s : r.structures) {
    if (s.box.empty()) continue;
    const bool object =
        s.role == StructureRole::kObject || s.role == StructureRole::kUnknown;
    if (!s.mask.empty() && s.mask.type() == CV_8UC1) {
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(s.mask.clone(), contours, cv::RETR_EXTERNAL,
                       cv::CHAIN_APPROX_SIMPLE);
      for (const std::vector<cv::Point>& c : contours) {
        if (c.size() < 3) continue;
        foxglove::PointsAnnotation* poly =
            Polygon(&a, ns, RoleColor(s.role), object ? 2.0 : 1.0);
        if (object)
          SetColor(poly->mutable_fill_color(), RoleColor(s.role, 0.3));
        for (const cv::Point& q : c)
          AddPoint(poly, s.box.x_min + q.x + 0.5, s.box.y_min + q.y + 0.5);
      }
    }
    foxglove::PointsAnnotation* box =
        Polygon(&a, ns, RoleColor(s.role, 0.8), 1.0);
    AddPoint(box, s.box.x_min, s.box.y_min);
    AddPoint(box, s.box.x_max + 1, s.box.y_min);
    AddPoint(box, s.box.x_max + 1, s.box.y_max + 1);
    AddPoint(box, s.box.x_min, s.box.y_max + 1);
    foxglove::TextAnnotation* t = a.add_texts();
    SetTime(t->mutable_timestamp(), ns);
    t->mutable_position()->set_x(s.box.x_min + 2);
    t->mutable_position()->set_y(s.box.y_min + 2);
    t->set_text(StructureText(r, s));
    t->set_font_size(12);
    SetColor(t->mutable_text_color(), {1, 1, 1, 1});
    SetColor(t->mutable_background_color(), RoleColor(s.role, 0.7));
  }
  for (const Detection& d : r.detections) {
    if (d.quad.size() < 3) continue;
    foxglove::PointsAnnotation* poly =
        Polygon(&a, ns, {1.0, 0.2, 0.8, 1.0}, 2.0);
    for (const Eigen::Vector2f& q : d.quad)
      AddPoint(poly, q.x() + 0.5, q.y() + 0.5);
  }
  return a;
}

void SetPose(foxglove::Pose* pose, const Eigen::Vector3f& position,
             const Eigen::Quaternionf& q) {
  pose->mutable_position()->set_x(position.x());
  pose->mutable_position()->set_y(position.y());
  pose->mutable_position()->set_z(position.z());
  pose->mutable_orientation()->set_x(q.x());
  pose->mutable_orientation()->set_y(q.y());
  pose->mutable_orientation()->set_z(q.z());
  pose->mutable_orientation()->set_w(q.w());
}

}  // namespace

foxglove::SceneUpdate SceneUpdateOf(const FrameResult& r, int64_t ns,
                                    const CameraIntrinsics& k) {
  foxglove::SceneUpdate u;
  foxglove::SceneEntityDeletion* del = u.add_deletions();
  SetTime(del->mutable_timestamp(), ns);
  del->set_type(foxglove::SceneEntityDeletion::ALL);
  for (const Structure& s : r.structures) {
    if (s.point_count == 0) continue;
    foxglove::SceneEntity* e = u.add_entities();
    SetTime(e->mutable_timestamp(), ns);
    e->set_frame_id(kFrameId);
    e->set_id(
        absl::StrCat("structure_", s.rank, "_", StructureRoleName(s.role)));
    foxglove::KeyValuePair* kv = e->add_metadata();
    kv->set_key("label");
    kv->set_value(StructureText(r, s));
    const OrientedBox& b = s.box3d;
    if (b.extent.allFinite() && b.extent.maxCoeff() > 0.0f &&
        b.axes.allFinite()) {
      Eigen::Matrix3f axes = b.axes;
      if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
      foxglove::CubePrimitive* cube = e->add_cubes();
      SetPose(cube->mutable_pose(), b.center,
              Eigen::Quaternionf(axes).normalized());
      cube->mutable_size()->set_x(b.extent.x());
      cube->mutable_size()->set_y(b.extent.y());
      cube->mutable_size()->set_z(b.extent.z());
      SetColor(cube->mutable_color(), RoleColor(s.role, 0.35));
    }
    if (s.centroid.allFinite()) {
      foxglove::SpherePrimitive* sphere = e->add_spheres();
      SetPose(sphere->mutable_pose(), s.centroid,
              Eigen::Quaternionf::Identity());
      sphere->mutable_size()->set_x(0.02);
      sphere->mutable_size()->set_y(0.02);
      sphere->mutable_size()->set_z(0.02);
      SetColor(sphere->mutable_color(), RoleColor(s.role));
      foxglove::TextPrimitive* text = e->add_texts();
      SetPose(text->mutable_pose(), s.centroid + Eigen::Vector3f(0, -0.03f, 0),
              Eigen::Quaternionf::Identity());
      text->set_billboard(true);
      text->set_font_size(14);
      text->set_scale_invariant(true);
      text->set_text(StructureText(r, s));
      SetColor(text->mutable_color(), {1, 1, 1, 1});
    }
  }
  // Each posed object's axes in the colour camera frame, 0.1 m long: x red,
  // y green, z blue (as in the overlays).
  for (size_t i = 0; i < r.detections.size(); ++i) {
    const Detection& d = r.detections[i];
    if (!d.pose.has_value()) continue;
    foxglove::SceneEntity* e = u.add_entities();
    SetTime(e->mutable_timestamp(), ns);
    e->set_frame_id(kFrameId);
    e->set_id(absl::StrCat("object_", i, "_pose"));
    foxglove::KeyValuePair* kv = e->add_metadata();
    kv->set_key("label");
    kv->set_value(d.label);
    const Rgba colours[3] = {
        {1, 0.15, 0.15, 1}, {0.15, 1, 0.15, 1}, {0.25, 0.45, 1, 1}};
    for (int axis = 0; axis < 3; ++axis) {
      foxglove::LinePrimitive* line = e->add_lines();
      line->set_type(foxglove::LinePrimitive::LINE_STRIP);
      line->set_thickness(3);
      line->set_scale_invariant(true);
      SetColor(line->mutable_color(), colours[axis]);
      SetPose(line->mutable_pose(), d.pose->translation_m, d.pose->rotation);
      line->add_points();  // the origin
      foxglove::Point3* end = line->add_points();
      if (axis == 0) end->set_x(0.1);
      if (axis == 1) end->set_y(0.1);
      if (axis == 2) end->set_z(0.1);
    }
  }
  if (k.width > 0) {
    int index = 0;
    for (const Plane& p : r.planes) {
      // The image outline cast onto the plane: n . (t ray) + d = 0.
      const Eigen::Vector3f n = p.coefficients.head<3>();
      const float d = p.coefficients[3];
      foxglove::SceneEntity* e = nullptr;
      foxglove::LinePrimitive* line = nullptr;
      for (const Eigen::Vector2f& q : p.outline) {
        const Eigen::Vector3f ray(static_cast<float>((q.x() - k.cx) / k.fx),
                                  static_cast<float>((q.y() - k.cy) / k.fy),
                                  1.0f);
        const float dn = n.dot(ray);
        if (std::abs(dn) < 1e-6f) continue;
        const float t = -d / dn;
        if (!(t > 0.0f) || !std::isfinite(t)) continue;
        if (line == nullptr) {
          e = u.add_entities();
          SetTime(e->mutable_timestamp(), ns);
          e->set_frame_id(kFrameId);
          e->set_id(absl::StrCat("plane_", index));
          line = e->add_lines();
          line->set_type(foxglove::LinePrimitive::LINE_LOOP);
          line->set_thickness(3);
          line->set_scale_invariant(true);
          SetColor(line->mutable_color(), PlaneColor(p.role));
          SetPose(line->mutable_pose(), Eigen::Vector3f::Zero(),
                  Eigen::Quaternionf::Identity());
        }
        const Eigen::Vector3f x = t * ray;
        foxglove::Point3* pt = line->add_points();
        pt->set_x(x.x());
        pt->set_y(x.y());
        pt->set_z(x.z());
      }
      ++index;
    }
  }
  return u;
}

absl::StatusOr<std::unique_ptr<FoxgloveWriter>> FoxgloveWriter::Create(
    const std::string& path) {
  DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<io::McapWriter> mcap,
                           io::McapWriter::Create(path, {.profile = ""}));
  std::unique_ptr<FoxgloveWriter> w(new FoxgloveWriter(std::move(mcap)));
  DISCERN_RETURN_IF_ERROR(w->Open());
  return w;
}

absl::Status FoxgloveWriter::Open() {
  struct Channel {
    const char* topic;
    const google::protobuf::Descriptor* type;
    uint16_t* id;
  };
  const Channel channels[] = {
      {"/discern/image", foxglove::RawImage::descriptor(), &image_},
      {"/discern/camera_info", foxglove::CameraCalibration::descriptor(),
       &calibration_},
      {"/discern/annotations", foxglove::ImageAnnotations::descriptor(),
       &annotations_},
      {"/discern/scene", foxglove::SceneUpdate::descriptor(), &scene_},
      {"/discern/result", v1::AnalyzeResult::descriptor(), &result_},
  };
  for (const Channel& c : channels) {
    DISCERN_ASSIGN_OR_RETURN(uint16_t schema,
                             mcap_->AddSchema(c.type->full_name(), "protobuf",
                                              DescriptorSet(c.type)));
    DISCERN_ASSIGN_OR_RETURN(*c.id,
                             mcap_->AddChannel(c.topic, "protobuf", schema));
  }
  return absl::OkStatus();
}

absl::Status FoxgloveWriter::Write(int64_t timestamp_ns,
                                   const FrameResult& result,
                                   const v1::AnalyzeResult& proto,
                                   const cv::Mat& rgb,
                                   const CameraIntrinsics& intrinsics) {
  const int64_t ns = std::max<int64_t>(timestamp_ns, 0);
  const uint64_t t = static_cast<uint64_t>(ns);
  if (!rgb.empty()) {
    if (rgb.type() != CV_8UC3 && rgb.type() != CV_8UC1)
      return absl::InvalidArgumentError(
          "rgb: must be CV_8UC3 (RGB) or CV_8UC1");
    foxglove::RawImage img;
    SetTime(img.mutable_timestamp(), ns);
    img.set_frame_id(kFrameId);
    img.set_width(rgb.cols);
    img.set_height(rgb.rows);
    img.set_encoding(rgb.channels() == 3 ? "rgb8" : "mono8");
    const size_t row = static_cast<size_t>(rgb.cols) * rgb.channels();
    img.set_step(static_cast<uint32_t>(row));
    std::string* data = img.mutable_data();
    data->resize(row * rgb.rows);
    for (int y = 0; y < rgb.rows; ++y)
      std::memcpy(data->data() + row * y, rgb.ptr(y), row);
    DISCERN_RETURN_IF_ERROR(
        mcap_->Write(image_, t, t, img.SerializeAsString()));
  }
  if (intrinsics.width > 0) {
    foxglove::CameraCalibration c;
    SetTime(c.mutable_timestamp(), ns);
    c.set_frame_id(kFrameId);
    c.set_width(intrinsics.width);
    c.set_height(intrinsics.height);
    c.set_distortion_model("plumb_bob");
    for (double v : intrinsics.distortion) c.add_d(v);
    for (double v : {intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy,
                     intrinsics.cy, 0.0, 0.0, 1.0})
      c.add_k(v);
    for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) c.add_r(v);
    for (double v : {intrinsics.fx, 0.0, intrinsics.cx, 0.0, 0.0, intrinsics.fy,
                     intrinsics.cy, 0.0, 0.0, 0.0, 1.0, 0.0})
      c.add_p(v);
    DISCERN_RETURN_IF_ERROR(
        mcap_->Write(calibration_, t, t, c.SerializeAsString()));
  }
  DISCERN_RETURN_IF_ERROR(mcap_->Write(
      annotations_, t, t, Annotations(result, ns).SerializeAsString()));
  DISCERN_RETURN_IF_ERROR(mcap_->Write(
      scene_, t, t, SceneUpdateOf(result, ns, intrinsics).SerializeAsString()));
  DISCERN_RETURN_IF_ERROR(
      mcap_->Write(result_, t, t, proto.SerializeAsString()));
  ++frames_;
  return absl::OkStatus();
}

absl::Status FoxgloveWriter::Close() { return mcap_->Close(); }

}  // namespace discern::client
