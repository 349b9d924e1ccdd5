#include "client/result_json.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/rle.h"

namespace discern::client {
namespace {

nlohmann::json Box(const PixelBox& b) {
  return nlohmann::json::array({b.x_min, b.y_min, b.x_max, b.y_max});
}

nlohmann::json Vec3(const Eigen::Vector3f& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

nlohmann::json Polygon(const std::vector<Eigen::Vector2f>& points) {
  nlohmann::json out = nlohmann::json::array();
  for (const Eigen::Vector2f& p : points) out.push_back({p.x(), p.y()});
  return out;
}

}  // namespace

const char* PlaneRoleName(PlaneRole role) {
  switch (role) {
    case PlaneRole::kSupport:
      return "support";
    case PlaneRole::kBackground:
      return "background";
    case PlaneRole::kUnknown:
      break;
  }
  return "unknown";
}

absl::StatusOr<nlohmann::json> FrameResultToJson(const FrameResult& result) {
  if (result.image_width <= 0 || result.image_height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("image size: must be positive, got ", result.image_width,
                     "x", result.image_height));
  }
  nlohmann::json j;
  j["frame_id"] = result.frame_id;
  j["timestamp"] = static_cast<double>(result.timestamp_ns) * 1e-9;
  nlohmann::json timings = nlohmann::json::object();
  for (const StageTiming& t : result.timings) timings[t.stage] = t.ms;
  j["timings_ms"] = timings;
  // The OBJECT structures lead the list (ranks 0 .. object_count - 1).
  j["object_count"] = result.object_count;

  std::vector<const Structure*> ranked;
  for (const Structure& s : result.structures) ranked.push_back(&s);
  std::stable_sort(
      ranked.begin(), ranked.end(),
      [](const Structure* a, const Structure* b) { return a->rank < b->rank; });
  nlohmann::json structures = nlohmann::json::array();
  for (const Structure* s : ranked) {
    absl::StatusOr<CocoRle> rle = EncodeBoxMaskRle(
        s->mask, s->box, result.image_width, result.image_height);
    if (!rle.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "structure of rank ", s->rank, ": ", rle.status().message()));
    }
    nlohmann::json features = nlohmann::json::object();
    for (const auto& [name, value] : s->features) features[name] = value;
    nlohmann::json o{{"rank", s->rank},
                     {"score", s->score},
                     {"bbox", Box(s->box)},
                     {"mask", RleToJson(*rle)},
                     {"centroid", Vec3(s->centroid)},
                     {"role", StructureRoleName(s->role)},
                     {"features", features}};
    if (std::string label = StructureLabel(result, *s); !label.empty())
      o["label"] = label;
    structures.push_back(std::move(o));
  }
  j["structures"] = std::move(structures);

  nlohmann::json planes = nlohmann::json::array();
  for (const Plane& p : result.planes) {
    planes.push_back({{"coefficients",
                       {p.coefficients[0], p.coefficients[1], p.coefficients[2],
                        p.coefficients[3]}},
                      {"inlier_count", p.inlier_count},
                      {"role", PlaneRoleName(p.role)},
                      {"outline", Polygon(p.outline)}});
  }
  j["planes"] = std::move(planes);

  nlohmann::json objects = nlohmann::json::array();
  for (const Detection& d : result.detections) {
    nlohmann::json o{
        {"label", d.label},           {"model_id", d.model_id},
        {"confidence", d.confidence}, {"inlier_count", d.inlier_count},
        {"quad", Polygon(d.quad)},    {"bbox", Box(d.box)}};
    o["structure_rank"] = nullptr;
    if (d.structure >= 0 &&
        d.structure < static_cast<int>(result.structures.size())) {
      o["structure_rank"] = result.structures[d.structure].rank;
    }
    o["centroid"] = d.has_3d ? Vec3(d.centroid) : nlohmann::json(nullptr);
    o["pose"] = nullptr;
    if (d.pose.has_value()) {
      const ObjectPose& pose = *d.pose;
      const Eigen::Quaternionf& q = pose.rotation;
      o["pose"] = {
          {"translation_m", Vec3(pose.translation_m)},
          {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}},
          {"reprojection_error_px", pose.reprojection_error_px},
          {"inliers", pose.inlier_count},
          {"source", pose.source == PoseSource::kFramePlane ? "frame_plane"
                                                            : "model_points"},
          {"model_scale_m_per_px", pose.model_scale_m_per_px}};
    }
    objects.push_back(std::move(o));
  }
  j["objects"] = std::move(objects);
  return j;
}

}  // namespace discern::client
