// File: core/io/ros_messages.cc

#include "core/io/ros_messages.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/common/status_macros.h"
#include "core/io/image_io.h"
#include "opencv2/imgproc.hpp"

namespace discern::io {
namespace {

// Reads the fields of one message; the first failure sticks and names the
// field being read.
class Reader {
 public:
  Reader(std::string_view bytes, MessageEncoding encoding) : data_(bytes) {
    if (encoding == MessageEncoding::kRos1) {
      ros1_ = true;
      return;
    }
    if (encoding != MessageEncoding::kCdr) {
      Error("", "the message encoding is neither CDR nor ROS 1");
      return;
    }
    if (data_.size() < 4) {
      Error("", "shorter than the 4-byte CDR encapsulation header");
      return;
    }
    const uint8_t kind = static_cast<uint8_t>(data_[1]);
    if (data_[0] != 0 ||
        (kind != 0x00 && kind != 0x01 && kind != 0x06 && kind != 0x07)) {
      Error(
          "",
          absl::StrCat(
              "CDR encapsulation 0x",
              absl::Hex(static_cast<uint8_t>(data_[0]), absl::kZeroPad2),
              absl::Hex(kind, absl::kZeroPad2),
              " is not supported (plain CDR or XCDR2, big or little endian)"));
      return;
    }
    big_endian_ = (kind & 1) == 0;
    max_align_ = kind >= 0x06 ? 4 : 8;
    origin_ = pos_ = 4;
  }

  bool ok() const { return status_.ok(); }
  const absl::Status& status() const { return status_; }
  void Field(const char* name) { field_ = name; }

  uint8_t U8() { return static_cast<uint8_t>(Int(1)); }
  uint32_t U32() { return static_cast<uint32_t>(Int(4)); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  double F64() {
    const uint64_t v = Int(8);
    double d;
    std::memcpy(&d, &v, 8);
    return d;
  }
  bool Bool() { return U8() != 0; }

  std::string String() {
    const uint32_t n = U32();
    if (!ok()) return {};
    if (n > remaining()) {
      Error(field_, absl::StrCat("string of ", n, " bytes, ", remaining(),
                                 " left in the message"));
      return {};
    }
    std::string_view s = data_.substr(pos_, n);
    pos_ += n;
    if (ros1_) return std::string(s);
    if (n == 0) return {};  // some writers send an empty string as length 0
    if (s.back() != '\0') {
      Error(field_,
            "string without its terminating NUL (not CDR, or another schema)");
      return {};
    }
    return std::string(s.substr(0, n - 1));
  }

  // A sequence's element count, checked against the bytes left.
  uint32_t Count(size_t min_element_bytes) {
    const uint32_t n = U32();
    if (ok() && min_element_bytes > 0 && n > remaining() / min_element_bytes) {
      Error(field_, absl::StrCat("sequence of ", n, " elements, ", remaining(),
                                 " bytes left in the message"));
      return 0;
    }
    return n;
  }

  std::string_view ByteSequence() {
    const uint32_t n = Count(1);
    if (!ok()) return {};
    std::string_view out = data_.substr(pos_, n);
    pos_ += n;
    return out;
  }

  RosHeader Header() {
    RosHeader h;
    if (ros1_) {
      Field("header.seq");
      U32();
    }
    Field("header.stamp");
    const int64_t sec =
        ros1_ ? static_cast<int64_t>(U32()) : static_cast<int64_t>(I32());
    const uint32_t nsec = U32();
    if (ok() && nsec >= 1000000000u)
      Error("header.stamp", absl::StrCat("nanoseconds ", nsec, " >= 1e9"));
    h.stamp_ns = sec * 1000000000 + nsec;
    Field("header.frame_id");
    h.frame_id = String();
    return h;
  }

  void Error(absl::string_view field, absl::string_view reason) {
    if (!status_.ok()) return;
    status_ = absl::InvalidArgumentError(
        field.empty() ? std::string(reason)
                      : absl::StrCat(field, ": ", reason));
  }

 private:
  size_t remaining() const { return data_.size() - pos_; }
  uint64_t Int(size_t n) {
    if (!ok()) return 0;
    if (!ros1_) {
      const size_t align = std::min(n, max_align_);
      const size_t rel = (pos_ - origin_) % align;
      if (rel != 0) {
        const size_t pad = align - rel;
        if (pad > remaining()) {
          Error(field_, "the message ends early");
          return 0;
        }
        pos_ += pad;
      }
    }
    if (n > remaining()) {
      Error(field_, "the message ends early");
      return 0;
    }
    uint64_t v = 0;
    for (size_t k = 0; k < n; ++k) {
      const uint64_t b = static_cast<uint8_t>(data_[pos_ + k]);
      v |= big_endian_ ? b << (8 * (n - 1 - k)) : b << (8 * k);
    }
    pos_ += n;
    return v;
  }

  std::string_view data_;
  size_t pos_ = 0;
  size_t origin_ = 0;
  size_t max_align_ = 8;
  bool big_endian_ = false;
  bool ros1_ = false;
  const char* field_ = "";
  absl::Status status_;
};

template <typename T>
absl::StatusOr<T> Finish(const Reader& r, const char* type, T value) {
  if (!r.ok())
    return absl::InvalidArgumentError(
        absl::StrCat(type, ": ", r.status().message()));
  return value;
}

absl::Status CheckSide(uint32_t width, uint32_t height, const char* type) {
  if (width == 0 || height == 0 || width > kMaxRosImageSide ||
      height > kMaxRosImageSide) {
    return absl::InvalidArgumentError(
        absl::StrCat(type, ": ", width, "x", height, " is outside 1..",
                     kMaxRosImageSide, " per side"));
  }
  return absl::OkStatus();
}

// Rows of `image` as a view, checked: step >= width * bytes_per_pixel and
// data >= step * height.
absl::Status CheckRows(const RosImage& image, int bytes_per_pixel) {
  DISCERN_RETURN_IF_ERROR(
      CheckSide(image.width, image.height, "sensor_msgs/Image"));
  const uint64_t row = uint64_t{image.width} * bytes_per_pixel;
  if (image.step < row) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sensor_msgs/Image: step ", image.step, " is shorter than a ",
        image.encoding, " row of ", row, " bytes"));
  }
  if (image.data.size() < uint64_t{image.step} * (image.height - 1) + row) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sensor_msgs/Image: ", image.data.size(), " data bytes for ",
        image.height, " rows of step ", image.step));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<RosHeader> DecodeHeader(std::string_view bytes,
                                       MessageEncoding encoding) {
  Reader r(bytes, encoding);
  RosHeader h = r.Header();
  return Finish(r, "std_msgs/Header", std::move(h));
}

absl::StatusOr<RosImage> DecodeImage(std::string_view bytes,
                                     MessageEncoding encoding) {
  Reader r(bytes, encoding);
  RosImage m;
  m.header = r.Header();
  r.Field("height");
  m.height = r.U32();
  r.Field("width");
  m.width = r.U32();
  r.Field("encoding");
  m.encoding = r.String();
  r.Field("is_bigendian");
  m.is_bigendian = r.Bool();
  r.Field("step");
  m.step = r.U32();
  r.Field("data");
  m.data = r.ByteSequence();
  return Finish(r, "sensor_msgs/Image", std::move(m));
}

absl::StatusOr<RosCompressedImage> DecodeCompressedImage(
    std::string_view bytes, MessageEncoding encoding) {
  Reader r(bytes, encoding);
  RosCompressedImage m;
  m.header = r.Header();
  r.Field("format");
  m.format = r.String();
  r.Field("data");
  m.data = r.ByteSequence();
  return Finish(r, "sensor_msgs/CompressedImage", std::move(m));
}

absl::StatusOr<RosCameraInfo> DecodeCameraInfo(std::string_view bytes,
                                               MessageEncoding encoding) {
  Reader r(bytes, encoding);
  RosCameraInfo m;
  m.header = r.Header();
  r.Field("height");
  m.height = r.U32();
  r.Field("width");
  m.width = r.U32();
  r.Field("distortion_model");
  m.distortion_model = r.String();
  r.Field("d");
  const uint32_t nd = r.Count(8);
  if (r.ok()) m.d.resize(nd);
  for (double& v : m.d) v = r.F64();
  r.Field("k");
  for (double& v : m.k) v = r.F64();
  r.Field("r");
  for (double& v : m.r) v = r.F64();
  r.Field("p");
  for (double& v : m.p) v = r.F64();
  // binning_x, binning_y and roi (x_offset, y_offset, height, width,
  // do_rectify) follow; they are read so that a short message is an error.
  r.Field("binning");
  r.U32();
  r.U32();
  r.Field("roi");
  for (int k = 0; k < 4; ++k) r.U32();
  r.Bool();
  return Finish(r, "sensor_msgs/CameraInfo", std::move(m));
}

absl::StatusOr<RosPointCloud2> DecodePointCloud2(std::string_view bytes,
                                                 MessageEncoding encoding) {
  Reader r(bytes, encoding);
  RosPointCloud2 m;
  m.header = r.Header();
  r.Field("height");
  m.height = r.U32();
  r.Field("width");
  m.width = r.U32();
  r.Field("fields");
  const uint32_t nf =
      r.Count(13);  // the smallest PointField: ROS 1's 4 + 4 + 1 + 4 bytes
  for (uint32_t i = 0; i < nf && r.ok(); ++i) {
    RosPointField f;
    r.Field("fields.name");
    f.name = r.String();
    r.Field("fields.offset");
    f.offset = r.U32();
    r.Field("fields.datatype");
    f.datatype = r.U8();
    r.Field("fields.count");
    f.count = r.U32();
    m.fields.push_back(std::move(f));
  }
  r.Field("is_bigendian");
  m.is_bigendian = r.Bool();
  r.Field("point_step");
  m.point_step = r.U32();
  r.Field("row_step");
  m.row_step = r.U32();
  r.Field("data");
  m.data = r.ByteSequence();
  r.Field("is_dense");
  m.is_dense = r.Bool();
  return Finish(r, "sensor_msgs/PointCloud2", std::move(m));
}

absl::StatusOr<std::vector<RosTransform>> DecodeTfMessage(
    std::string_view bytes, MessageEncoding encoding) {
  Reader r(bytes, encoding);
  std::vector<RosTransform> out;
  r.Field("transforms");
  const uint32_t n = r.Count(64);  // at least the 7 float64 of a transform
  for (uint32_t i = 0; i < n && r.ok(); ++i) {
    RosTransform t;
    t.header = r.Header();
    r.Field("child_frame_id");
    t.child_frame_id = r.String();
    r.Field("transform.translation");
    const double tx = r.F64(), ty = r.F64(), tz = r.F64();
    r.Field("transform.rotation");
    const double qx = r.F64(), qy = r.F64(), qz = r.F64(), qw = r.F64();
    if (!r.ok()) break;
    Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!std::isfinite(q.norm()) || q.norm() < 1e-6 || !std::isfinite(tx) ||
        !std::isfinite(ty) || !std::isfinite(tz)) {
      r.Error("transform",
              absl::StrCat(t.header.frame_id, " -> ", t.child_frame_id,
                           ": not a finite transform with a unit quaternion"));
      break;
    }
    t.parent_from_child = Eigen::Isometry3d::Identity();
    t.parent_from_child.linear() = q.normalized().toRotationMatrix();
    t.parent_from_child.translation() = Eigen::Vector3d(tx, ty, tz);
    out.push_back(std::move(t));
  }
  return Finish(r, "tf2_msgs/TFMessage", std::move(out));
}

absl::StatusOr<DecodedColor> ColorFromImage(const RosImage& image) {
  const std::string& e = image.encoding;
  int channels = 0;
  if (e == "rgb8" || e == "bgr8")
    channels = 3;
  else if (e == "rgba8" || e == "bgra8")
    channels = 4;
  else if (e == "mono8" || e == "8UC1")
    channels = 1;
  else
    return absl::InvalidArgumentError(
        absl::StrCat("sensor_msgs/Image: colour encoding \"", e,
                     "\" is not supported (rgb8, bgr8, rgba8, bgra8, mono8)"));
  DISCERN_RETURN_IF_ERROR(CheckRows(image, channels));
  const cv::Mat view(static_cast<int>(image.height),
                     static_cast<int>(image.width), CV_8UC(channels),
                     const_cast<char*>(image.data.data()), image.step);
  DecodedColor out;
  if (channels == 1) {
    out.image = view.clone();
    out.format = ColorFormat::kMono8;
  } else if (channels == 3) {
    out.image = view.clone();
    out.format = e == "rgb8" ? ColorFormat::kRgb8 : ColorFormat::kBgr8;
  } else {
    cv::cvtColor(view, out.image,
                 e == "rgba8" ? cv::COLOR_RGBA2RGB : cv::COLOR_BGRA2RGB);
    out.format = ColorFormat::kRgb8;
  }
  return out;
}

absl::StatusOr<DecodedColor> ColorFromCompressedImage(
    const RosCompressedImage& image) {
  absl::StatusOr<cv::Mat> decoded =
      DecodeColorImage(image.data, {.keep_gray = true});
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("sensor_msgs/CompressedImage (format \"", image.format,
                     "\"): ", decoded.status().message()));
  }
  DecodedColor out;
  out.image = *std::move(decoded);
  out.format =
      out.image.channels() == 1 ? ColorFormat::kMono8 : ColorFormat::kRgb8;
  return out;
}

absl::StatusOr<cv::Mat> DepthFromImage(const RosImage& image,
                                       double units_per_metre) {
  const std::string& e = image.encoding;
  const bool u16 = e == "16UC1" || e == "mono16";
  if (!u16 && e != "32FC1") {
    return absl::InvalidArgumentError(absl::StrCat(
        "sensor_msgs/Image: depth encoding \"", e,
        "\" is not supported (16UC1 or mono16 in mm, 32FC1 in m)"));
  }
  if (!(units_per_metre > 0.0) || !std::isfinite(units_per_metre))
    return absl::InvalidArgumentError(
        "depth units_per_metre: must be finite and > 0");
  DISCERN_RETURN_IF_ERROR(CheckRows(image, u16 ? 2 : 4));
  const int h = static_cast<int>(image.height),
            w = static_cast<int>(image.width);
  cv::Mat depth(h, w, CV_32FC1);
  const bool swap =
      image.is_bigendian != (std::endian::native == std::endian::big);
  const float scale = static_cast<float>(1.0 / units_per_metre);
  for (int y = 0; y < h; ++y) {
    const unsigned char* row =
        reinterpret_cast<const unsigned char*>(image.data.data()) +
        size_t{image.step} * y;
    float* out = depth.ptr<float>(y);
    if (u16) {
      for (int x = 0; x < w; ++x) {
        const uint16_t v =
            swap ? static_cast<uint16_t>(row[2 * x] << 8 | row[2 * x + 1])
                 : static_cast<uint16_t>(row[2 * x] | row[2 * x + 1] << 8);
        out[x] = v * scale;
      }
    } else {
      for (int x = 0; x < w; ++x) {
        uint32_t bits;
        std::memcpy(&bits, row + 4 * x, 4);
        if (swap) bits = __builtin_bswap32(bits);
        float z;
        std::memcpy(&z, &bits, 4);
        if (std::isnan(z) || std::isinf(z)) z = 0.0f;
        if (z < 0.0f) {
          return absl::InvalidArgumentError(
              absl::StrCat("sensor_msgs/Image: 32FC1 depth ", z, " m at (", x,
                           ", ", y, ") is negative"));
        }
        out[x] = z;
      }
    }
  }
  return depth;
}

absl::StatusOr<cv::Mat> DepthFromCompressedImage(
    const RosCompressedImage& image, double units_per_metre) {
  const std::vector<std::string> parts = absl::StrSplit(image.format, ';');
  const std::string original(absl::StripAsciiWhitespace(parts[0]));
  const std::string rest =
      parts.size() > 1 ? std::string(absl::StripAsciiWhitespace(parts[1])) : "";
  auto fail = [&](absl::string_view reason) {
    return absl::InvalidArgumentError(
        absl::StrCat("sensor_msgs/CompressedImage (format \"", image.format,
                     "\"): ", reason));
  };
  if (!absl::StartsWith(rest, "compressedDepth"))
    return fail(
        "depth needs compressed_depth_image_transport's format \"16UC1; "
        "compressedDepth png\"");
  const std::string codec(
      absl::StripAsciiWhitespace(absl::StripPrefix(rest, "compressedDepth")));
  if (!codec.empty() && codec != "png")
    return fail(absl::StrCat("compressedDepth codec \"", codec,
                             "\" is not supported (png)"));
  if (original != "16UC1" && original != "mono16" && original != "32FC1")
    return fail(
        absl::StrCat("compressedDepth of \"", original, "\" (16UC1 or 32FC1)"));
  constexpr size_t kHeader = 12;
  if (image.data.size() <= kHeader)
    return fail("shorter than compressedDepth's 12-byte header");
  float quant[2];
  std::memcpy(quant, image.data.data() + 4,
              8);  // little endian, as the transport writes it
  absl::StatusOr<cv::Mat> png;
  if (original == "32FC1") {
    png = DecodeDepthImage(image.data.substr(kHeader),
                           1.0);  // raw quantised inverse depth
    if (!png.ok()) return fail(png.status().message());
    if (!std::isfinite(quant[0]) || !std::isfinite(quant[1]))
      return fail("the quantisation parameters are not finite");
    cv::Mat& d = *png;
    for (int y = 0; y < d.rows; ++y) {
      float* row = d.ptr<float>(y);
      for (int x = 0; x < d.cols; ++x) {
        const float v = row[x];
        const float z = v > 0.0f ? quant[0] / (v - quant[1]) : 0.0f;
        row[x] = std::isfinite(z) && z > 0.0f ? z : 0.0f;
      }
    }
    return png;
  }
  if (!(units_per_metre > 0.0) || !std::isfinite(units_per_metre))
    return absl::InvalidArgumentError(
        "depth units_per_metre: must be finite and > 0");
  png = DecodeDepthImage(image.data.substr(kHeader), units_per_metre);
  if (!png.ok()) return fail(png.status().message());
  return png;
}

absl::StatusOr<CameraIntrinsics> IntrinsicsFromCameraInfo(
    const RosCameraInfo& info) {
  CameraIntrinsics k;
  k.width =
      static_cast<int>(std::min<uint32_t>(info.width, kMaxRosImageSide + 1));
  k.height =
      static_cast<int>(std::min<uint32_t>(info.height, kMaxRosImageSide + 1));
  k.fx = info.k[0];
  k.fy = info.k[4];
  k.cx = info.k[2];
  k.cy = info.k[5];
  const bool opencv_model = info.distortion_model == "plumb_bob" ||
                            info.distortion_model == "rational_polynomial";
  for (size_t i = 0; i < info.d.size(); ++i) {
    if (info.d[i] == 0.0) continue;
    if (!opencv_model || i >= 5) {
      return absl::InvalidArgumentError(absl::StrCat(
          "sensor_msgs/CameraInfo: distortion model \"", info.distortion_model,
          "\" with d[", i, "] = ", info.d[i],
          " is not supported (plumb_bob, or rational_polynomial with k4..k6 = "
          "0)"));
    }
    k.distortion[i] = info.d[i];
  }
  if (absl::Status s = Validate(k); !s.ok())
    return absl::InvalidArgumentError(
        absl::StrCat("sensor_msgs/CameraInfo: ", s.message()));
  return k;
}

namespace {

// PointField datatypes.
constexpr uint8_t kInt8 = 1, kUint8 = 2, kInt16 = 3, kUint16 = 4, kInt32 = 5,
                  kUint32 = 6, kFloat32 = 7, kFloat64 = 8;

int DatatypeBytes(uint8_t t) {
  switch (t) {
    case kInt8:
    case kUint8:
      return 1;
    case kInt16:
    case kUint16:
      return 2;
    case kInt32:
    case kUint32:
    case kFloat32:
      return 4;
    case kFloat64:
      return 8;
  }
  return 0;
}

uint64_t LoadBits(const unsigned char* p, int n, bool big_endian) {
  uint64_t v = 0;
  for (int k = 0; k < n; ++k) {
    const uint64_t b = p[k];
    v |= big_endian ? b << (8 * (n - 1 - k)) : b << (8 * k);
  }
  return v;
}

double LoadNumber(const unsigned char* p, uint8_t type, bool big_endian) {
  const uint64_t bits = LoadBits(p, DatatypeBytes(type), big_endian);
  switch (type) {
    case kFloat32: {
      float f;
      const uint32_t b = static_cast<uint32_t>(bits);
      std::memcpy(&f, &b, 4);
      return f;
    }
    case kFloat64: {
      double d;
      std::memcpy(&d, &bits, 8);
      return d;
    }
    case kInt8:
      return static_cast<int8_t>(bits);
    case kInt16:
      return static_cast<int16_t>(bits);
    case kInt32:
      return static_cast<int32_t>(bits);
    default:
      return static_cast<double>(bits);
  }
}

}  // namespace

absl::StatusOr<PointCloud> CloudFromPointCloud2(const RosPointCloud2& m) {
  auto fail = [](absl::string_view reason) {
    return absl::InvalidArgumentError(
        absl::StrCat("sensor_msgs/PointCloud2: ", reason));
  };
  if (m.height == 0 || m.width == 0 || m.height > kMaxRosImageSide ||
      uint64_t{m.width} * m.height >
          uint64_t{kMaxRosImageSide} * kMaxRosImageSide / 16) {
    return fail(
        absl::StrCat(m.width, "x", m.height, " points is empty or too many"));
  }
  const RosPointField* xyz[3] = {nullptr, nullptr, nullptr};
  const RosPointField* rgb = nullptr;
  for (const RosPointField& f : m.fields) {
    const int bytes = DatatypeBytes(f.datatype);
    if (bytes == 0)
      return fail(absl::StrCat("field \"", f.name, "\" has unknown datatype ",
                               int{f.datatype}));
    if (uint64_t{f.offset} +
            static_cast<uint64_t>(bytes) * std::max<uint32_t>(f.count, 1) >
        m.point_step)
      return fail(absl::StrCat("field \"", f.name, "\" at offset ", f.offset,
                               " runs past point_step ", m.point_step));
    if (f.name == "x") xyz[0] = &f;
    if (f.name == "y") xyz[1] = &f;
    if (f.name == "z") xyz[2] = &f;
    if (f.name == "rgb" || f.name == "rgba") rgb = &f;
  }
  for (int k = 0; k < 3; ++k) {
    if (xyz[k] == nullptr)
      return fail(absl::StrCat("no \"", std::string(1, "xyz"[k]), "\" field"));
    if (xyz[k]->datatype != kFloat32 && xyz[k]->datatype != kFloat64)
      return fail(absl::StrCat("field \"", std::string(1, "xyz"[k]),
                               "\" is not FLOAT32 or FLOAT64"));
  }
  if (rgb != nullptr && DatatypeBytes(rgb->datatype) != 4)
    return fail(absl::StrCat("field \"", rgb->name,
                             "\" is not 4 bytes (packed 0x00RRGGBB)"));
  if (uint64_t{m.row_step} < uint64_t{m.point_step} * m.width)
    return fail(absl::StrCat("row_step ", m.row_step, " is shorter than ",
                             m.width, " points of ", m.point_step, " bytes"));
  if (m.data.size() < uint64_t{m.row_step} * m.height)
    return fail(absl::StrCat(m.data.size(), " data bytes for ", m.height,
                             " rows of ", m.row_step));
  PointCloud cloud;
  cloud.width = static_cast<int>(m.width);
  cloud.height = static_cast<int>(m.height);
  const size_t n = size_t{m.width} * m.height;
  cloud.points.resize(n);
  if (rgb != nullptr) cloud.colors.resize(n);
  const unsigned char* base =
      reinterpret_cast<const unsigned char*>(m.data.data());
  for (uint32_t y = 0; y < m.height; ++y) {
    for (uint32_t x = 0; x < m.width; ++x) {
      const unsigned char* p =
          base + size_t{m.row_step} * y + size_t{m.point_step} * x;
      const size_t i = size_t{y} * m.width + x;
      Eigen::Vector3f v;
      for (int k = 0; k < 3; ++k)
        v[k] = static_cast<float>(
            LoadNumber(p + xyz[k]->offset, xyz[k]->datatype, m.is_bigendian));
      cloud.points[i] = IsValidPoint(v) ? v : InvalidPoint();
      if (rgb != nullptr) {
        const uint32_t c =
            static_cast<uint32_t>(LoadBits(p + rgb->offset, 4, m.is_bigendian));
        cloud.colors[i] = {static_cast<uint8_t>(c >> 16),
                           static_cast<uint8_t>(c >> 8),
                           static_cast<uint8_t>(c)};
      }
    }
  }
  if (cloud.height == 1) cloud.width = static_cast<int>(n);
  return cloud;
}

}  // namespace discern::io
