#include "frame_codec.h"

#include <draco/attributes/geometry_attribute.h>
#include <draco/attributes/point_attribute.h>
#include <draco/compression/config/compression_shared.h>
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/mesh/mesh.h>
#include <draco/point_cloud/point_cloud.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>

namespace essgraph::codec {
namespace {

Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

constexpr std::size_t kDracoHeaderSize = 11;  // "DRACO", major, minor, type, method, u16 flags

// `what`: "positions hold N floats" / "grid positions hold N ints".
Status CheckCountAndSpeed(std::size_t values, const char* what, const char* unit, std::uint32_t num_vertices,
                          const EncodeOptions& options) {
  if (num_vertices == 0) return InvalidArgument("frame has no vertices");
  if (values != std::size_t(num_vertices) * 3)
    return InvalidArgument(std::string(what) + " hold " + std::to_string(values) + " " + unit + ", expected " +
                           std::to_string(std::size_t(num_vertices) * 3) + " (" + std::to_string(num_vertices) +
                           " vertices x 3)");
  if (options.encoding_speed < 0 || options.encoding_speed > 10 || options.decoding_speed < 0 ||
      options.decoding_speed > 10)
    return InvalidArgument("encoding/decoding speed outside [0, 10]");
  return Status::Ok();
}

Status CheckPositions(std::span<const float> xyz, std::uint32_t num_vertices, const EncodeOptions& options) {
  if (Status st = CheckCountAndSpeed(xyz.size(), "positions", "floats", num_vertices, options); !st.ok()) return st;
  if (options.quantization_bits < kMinQuantisationBits || options.quantization_bits > kMaxQuantisationBits)
    return InvalidArgument("quantization_bits " + std::to_string(options.quantization_bits) + " outside [" +
                           std::to_string(kMinQuantisationBits) + ", " + std::to_string(kMaxQuantisationBits) + "]");
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    if (!std::isfinite(xyz[i]))
      return InvalidArgument("vertex " + std::to_string(i / 3) + " has a non-finite coordinate");
  }
  return Status::Ok();
}

// Sets the point count and adds one 3-component attribute of 4-byte values with identity mapping,
// copying `values` (num_vertices x 3, row-major) in.
template <class T>
void AddXyzAttribute(draco::GeometryAttribute::Type type, draco::DataType data_type, std::span<const T> values,
                     std::uint32_t num_vertices, draco::PointCloud* pc) {
  static_assert(sizeof(T) == 4);
  pc->set_num_points(num_vertices);
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, 3, data_type, false, sizeof(T) * 3, 0);
  const int id = pc->AddAttribute(ga, /*identity_mapping=*/true, num_vertices);
  pc->attribute(id)->buffer()->Write(0, values.data(), values.size_bytes());
}

// The float32 xyz POSITION attribute.
void AddPositions(std::span<const float> xyz, std::uint32_t num_vertices, draco::PointCloud* pc) {
  AddXyzAttribute(draco::GeometryAttribute::POSITION, draco::DT_FLOAT32, xyz, num_vertices, pc);
}

void CopyOut(const draco::EncoderBuffer& buffer, EncodedFrame* out) {
  out->bytes.assign(reinterpret_cast<const std::uint8_t*>(buffer.data()),
                    reinterpret_cast<const std::uint8_t*>(buffer.data()) + buffer.size());
}

// Encodes `pc` (one attribute of `type`) as an order-preserving point cloud: sequential encoding,
// difference prediction along vertex order, and Draco's quantisation when `quantization_bits` > 0
// (float positions; 0 for integer values, which Draco then codes losslessly).
Status EncodeSequentialPointCloud(const draco::PointCloud& pc, draco::GeometryAttribute::Type type,
                                  int quantization_bits, const EncodeOptions& options, const char* what,
                                  EncodedFrame* out) {
  draco::Encoder encoder;
  // Sequential, explicitly: with quantisation and speed < 10 Draco would pick the kd-tree encoding,
  // which reorders points.
  encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  encoder.SetSpeedOptions(options.encoding_speed, options.decoding_speed);
  if (quantization_bits > 0) encoder.SetAttributeQuantization(type, quantization_bits);
  if (draco::Status st = encoder.SetAttributePredictionScheme(type, draco::PREDICTION_DIFFERENCE); !st.ok())
    return Internal(std::string("draco prediction scheme: ") + st.error_msg());
  draco::EncoderBuffer buffer;
  if (draco::Status st = encoder.EncodePointCloudToBuffer(pc, &buffer); !st.ok())
    return Internal(std::string("draco ") + what + " encode: " + st.error_msg());
  CopyOut(buffer, out);
  return Status::Ok();
}

// Copies a decoded POSITION attribute (float32 or convertible, 3 components) point by point.
Status ExtractPositions(const draco::PointCloud& pc, std::vector<float>* xyz) {
  const draco::PointAttribute* att = pc.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (att == nullptr) return DataLoss("stream has no POSITION attribute");
  if (att->num_components() != 3)
    return DataLoss("POSITION attribute has " + std::to_string(int(att->num_components())) + " components, expected 3");
  // Numbers only: Draco would read the bytes of a bool attribute as C++ bools, any value other than 0 or 1
  // being undefined behaviour.
  if (att->data_type() <= draco::DT_INVALID || att->data_type() >= draco::DT_BOOL)
    return DataLoss("POSITION attribute has data type " + std::to_string(int(att->data_type())) + ", not a number");
  const std::uint32_t n = pc.num_points();
  xyz->resize(std::size_t(n) * 3);
  float* dst = xyz->data();
  const bool contiguous_float = att->data_type() == draco::DT_FLOAT32 && att->byte_stride() == 12 &&
                                att->is_mapping_identity() && att->byte_offset() == 0 && att->buffer() != nullptr &&
                                att->buffer()->data_size() >= std::size_t(n) * 12;
  if (contiguous_float) {
    std::memcpy(dst, att->buffer()->data(), std::size_t(n) * 12);
  } else {
    if (att->size() == 0 && n > 0) return DataLoss("POSITION attribute has no values");
    for (std::uint32_t i = 0; i < n; ++i) {
      const draco::AttributeValueIndex v = att->mapped_index(draco::PointIndex(i));
      if (v.value() >= att->size()) return DataLoss("POSITION mapping out of range at point " + std::to_string(i));
      if (!att->ConvertValue<float, 3>(v, dst + std::size_t(i) * 3))
        return DataLoss("POSITION values cannot be read as float");
    }
  }
  for (std::size_t i = 0; i < xyz->size(); ++i) {
    if (!std::isfinite(dst[i])) return DataLoss("decoded vertex " + std::to_string(i / 3) + " is not finite");
  }
  return Status::Ok();
}

// The checks both order-preserving decoders make on the 11-byte header and the point count before
// Draco sees the bytes (so that a corrupt count never sizes an allocation).
Status CheckSequentialPointCloud(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices) {
  if (expected_vertices == 0) return InvalidArgument("expected vertex count is 0");
  StreamInfo info;
  if (Status st = InspectStream(bytes, &info); !st.ok()) return st;
  if (info.is_mesh)
    return DataLoss(
        "frame is a Draco mesh (edgebreaker): its vertex order is not the topology's, cannot decode "
        "to positions");
  if (!info.order_preserving)
    return DataLoss("frame is a Draco point cloud with encoder method " + std::to_string(info.method) +
                    " (kd-tree), which reorders vertices; expected the sequential encoding");
  if (info.version_major != 2)
    return DataLoss("Draco bitstream version " + std::to_string(info.version_major) + "." +
                    std::to_string(info.version_minor) + " is not supported (expected 2.x)");
  if (info.flags != 0)
    return DataLoss("Draco frame has header flags " + std::to_string(info.flags) +
                    " (metadata?); "
                    "frames carry positions only");
  if (info.num_points < 0)
    return DataLoss("frame bytes truncated: " + std::to_string(bytes.size()) + " bytes, no point count");
  if (info.num_points != std::int64_t(expected_vertices))
    return DataLoss("frame has " + std::to_string(info.num_points) + " vertices, the topology has " +
                    std::to_string(expected_vertices));
  return Status::Ok();
}

// Decodes a checked sequential point cloud with exactly one attribute and `expected_vertices` points.
Status DecodeCheckedPointCloud(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices,
                               std::unique_ptr<draco::PointCloud>* out) {
  if (Status st = CheckSequentialPointCloud(bytes, expected_vertices); !st.ok()) return st;
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  draco::Decoder decoder;
  std::unique_ptr<draco::PointCloud> pc;
  try {  // Draco reports errors by status, but a corrupt count can still make a container throw
    auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
    if (!decoded.ok()) return DataLoss(std::string("corrupt Draco frame: ") + decoded.status().error_msg());
    pc = std::move(decoded).value();
  } catch (const std::exception& e) {
    return DataLoss(std::string("corrupt Draco frame: ") + e.what());
  }
  if (pc == nullptr) return DataLoss("corrupt Draco frame: no geometry");
  if (pc->num_points() != expected_vertices)
    return DataLoss("frame has " + std::to_string(pc->num_points()) + " vertices, the topology has " +
                    std::to_string(expected_vertices));
  if (pc->num_attributes() != 1)
    return DataLoss("frame has " + std::to_string(pc->num_attributes()) + " attributes, expected one");
  *out = std::move(pc);
  return Status::Ok();
}

// ----- temporal grid helpers -----

Status CheckGrid(std::span<const std::int32_t> q, const char* what) {
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (q[i] > kMaxGridValue || q[i] < -kMaxGridValue)
      return InvalidArgument(std::string(what) + ": vertex " + std::to_string(i / 3) + " has grid value " +
                             std::to_string(q[i]) + ", beyond +-" + std::to_string(kMaxGridValue));
  }
  return Status::Ok();
}

// Encodes int32 values (num_vertices x 3) losslessly: sequential point cloud, one GENERIC INT32
// attribute, difference prediction along vertex order (Draco then entropy-codes the corrections).
Status EncodeInt32Cloud(std::span<const std::int32_t> values, std::uint32_t num_vertices, const EncodeOptions& options,
                        EncodedFrame* out) {
  draco::PointCloud pc;
  AddXyzAttribute(draco::GeometryAttribute::GENERIC, draco::DT_INT32, values, num_vertices, &pc);
  return EncodeSequentialPointCloud(pc, draco::GeometryAttribute::GENERIC, 0, options, "grid", out);
}

Status DecodeInt32Cloud(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices,
                        std::vector<std::int32_t>* values) {
  std::unique_ptr<draco::PointCloud> pc;
  if (Status st = DecodeCheckedPointCloud(bytes, expected_vertices, &pc); !st.ok()) return st;
  const draco::PointAttribute* att = pc->attribute(0);
  if (att == nullptr || att->attribute_type() != draco::GeometryAttribute::GENERIC)
    return DataLoss("frame is not a grid frame (its attribute is not GENERIC; float positions?)");
  if (att->num_components() != 3)
    return DataLoss("grid attribute has " + std::to_string(int(att->num_components())) + " components, expected 3");
  if (att->data_type() != draco::DT_INT32) return DataLoss("grid attribute is not int32");
  const std::uint32_t n = pc->num_points();
  values->resize(std::size_t(n) * 3);
  std::int32_t* dst = values->data();
  if (att->byte_stride() == 12 && att->is_mapping_identity() && att->byte_offset() == 0 && att->buffer() != nullptr &&
      att->buffer()->data_size() >= std::size_t(n) * 12) {
    std::memcpy(dst, att->buffer()->data(), std::size_t(n) * 12);
  } else {
    if (att->size() == 0) return DataLoss("grid attribute has no values");
    for (std::uint32_t i = 0; i < n; ++i) {
      const draco::AttributeValueIndex v = att->mapped_index(draco::PointIndex(i));
      if (v.value() >= att->size()) return DataLoss("grid mapping out of range at point " + std::to_string(i));
      if (!att->ConvertValue<std::int32_t, 3>(v, dst + std::size_t(i) * 3))
        return DataLoss("grid values cannot be read as int32");
    }
  }
  return Status::Ok();
}

// r = q - prev1 (order 1) or q - 2 prev1 + prev2 (order 2). Inputs are within kMaxGridValue, so
// |r| < 2^30 and fits.
void Residual(int order, std::span<const std::int32_t> q, std::span<const std::int32_t> prev1,
              std::span<const std::int32_t> prev2, std::vector<std::int32_t>* r) {
  r->resize(q.size());
  if (order == 1) {
    for (std::size_t i = 0; i < q.size(); ++i) (*r)[i] = q[i] - prev1[i];
  } else {
    for (std::size_t i = 0; i < q.size(); ++i) (*r)[i] = q[i] - 2 * prev1[i] + prev2[i];
  }
}

}  // namespace

Status EncodePositions(std::span<const float> xyz, std::uint32_t num_vertices, const EncodeOptions& options,
                       EncodedFrame* out) {
  if (Status st = CheckPositions(xyz, num_vertices, options); !st.ok()) return st;
  draco::PointCloud pc;
  AddPositions(xyz, num_vertices, &pc);
  return EncodeSequentialPointCloud(pc, draco::GeometryAttribute::POSITION, options.quantization_bits, options,
                                    "point-cloud", out);
}

Status EncodeMeshEdgebreaker(std::span<const float> xyz, std::uint32_t num_vertices,
                             std::span<const std::uint32_t> triangles, const EncodeOptions& options,
                             EncodedFrame* out) {
  if (Status st = CheckPositions(xyz, num_vertices, options); !st.ok()) return st;
  if (triangles.empty() || triangles.size() % 3 != 0)
    return InvalidArgument("triangles hold " + std::to_string(triangles.size()) +
                           " indices, expected a positive multiple of 3");
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    if (triangles[i] >= num_vertices)
      return InvalidArgument("triangle " + std::to_string(i / 3) + " references vertex " +
                             std::to_string(triangles[i]) + " of " + std::to_string(num_vertices));
  }
  draco::Mesh mesh;
  AddPositions(xyz, num_vertices, &mesh);
  mesh.SetNumFaces(triangles.size() / 3);
  for (std::size_t f = 0; f < triangles.size() / 3; ++f) {
    mesh.SetFace(draco::FaceIndex(std::uint32_t(f)),
                 {draco::PointIndex(triangles[3 * f]), draco::PointIndex(triangles[3 * f + 1]),
                  draco::PointIndex(triangles[3 * f + 2])});
  }
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  encoder.SetSpeedOptions(options.encoding_speed, options.decoding_speed);
  encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, options.quantization_bits);
  draco::EncoderBuffer buffer;
  if (draco::Status st = encoder.EncodeMeshToBuffer(mesh, &buffer); !st.ok())
    return Internal(std::string("draco edgebreaker encode: ") + st.error_msg());
  CopyOut(buffer, out);
  return Status::Ok();
}

Status InspectStream(std::span<const std::uint8_t> bytes, StreamInfo* info) {
  if (bytes.empty()) return DataLoss("empty frame bytes");
  if (bytes.size() < kDracoHeaderSize)
    return DataLoss("frame bytes truncated: " + std::to_string(bytes.size()) + " bytes, a Draco header needs " +
                    std::to_string(kDracoHeaderSize));
  if (std::memcmp(bytes.data(), "DRACO", 5) != 0) return DataLoss("frame bytes are not Draco (no DRACO magic)");
  StreamInfo r;
  r.version_major = bytes[5];
  r.version_minor = bytes[6];
  const int type = bytes[7];
  r.method = bytes[8];
  r.flags = std::uint16_t(bytes[9] | (bytes[10] << 8));
  if (type == draco::POINT_CLOUD) {
    r.is_mesh = false;
    r.order_preserving = r.method == draco::POINT_CLOUD_SEQUENTIAL_ENCODING;
    // The sequential point-cloud body starts with the int32 point count (little-endian).
    if (r.order_preserving && r.flags == 0 && bytes.size() >= kDracoHeaderSize + 4) {
      std::uint32_t n = 0;
      for (int k = 3; k >= 0; --k) n = (n << 8) | bytes[kDracoHeaderSize + k];
      r.num_points = std::int64_t(n);
    }
  } else if (type == draco::TRIANGULAR_MESH) {
    r.is_mesh = true;
    r.order_preserving = false;  // edgebreaker reorders; sequential meshes are refused (see header)
  } else {
    return DataLoss("Draco stream of unknown geometry type " + std::to_string(type));
  }
  *info = r;
  return Status::Ok();
}

Status DecodePositions(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices, std::vector<float>* xyz) {
  std::unique_ptr<draco::PointCloud> pc;
  if (Status st = DecodeCheckedPointCloud(bytes, expected_vertices, &pc); !st.ok()) return st;
  return ExtractPositions(*pc, xyz);
}

Status DecodeMeshUnordered(std::span<const std::uint8_t> bytes, std::vector<float>* xyz,
                           std::vector<std::uint32_t>* triangles) {
  StreamInfo info;
  if (Status st = InspectStream(bytes, &info); !st.ok()) return st;
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  draco::Decoder decoder;
  std::unique_ptr<draco::Mesh> mesh;
  triangles->clear();
  try {
    if (!info.is_mesh) {
      auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
      if (!decoded.ok()) return DataLoss(std::string("corrupt Draco point cloud: ") + decoded.status().error_msg());
      return ExtractPositions(*decoded.value(), xyz);
    }
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) return DataLoss(std::string("corrupt Draco mesh: ") + decoded.status().error_msg());
    mesh = std::move(decoded).value();
  } catch (const std::exception& e) {
    return DataLoss(std::string("corrupt Draco stream: ") + e.what());
  }
  if (Status st = ExtractPositions(*mesh, xyz); !st.ok()) return st;
  triangles->resize(std::size_t(mesh->num_faces()) * 3);
  for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
    const auto& face = mesh->face(f);
    for (int k = 0; k < 3; ++k) {
      if (face[k].value() >= mesh->num_points()) return DataLoss("decoded face references a missing point");
      (*triangles)[std::size_t(f.value()) * 3 + k] = face[k].value();
    }
  }
  return Status::Ok();
}

double QuantisationRange(std::span<const float> xyz) {
  if (xyz.size() < 3) return 0.0;
  float lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = xyz[k];
  for (std::size_t i = 3; i + 2 < xyz.size(); i += 3) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], xyz[i + k]);
      hi[k] = std::max(hi[k], xyz[i + k]);
    }
  }
  double range = 0;
  for (int k = 0; k < 3; ++k) range = std::max(range, double(hi[k]) - double(lo[k]));
  return range;
}

double MaxQuantisationError(double range, int bits) { return std::ldexp(range, -bits); }

// ----- temporal grid ---------------------------------------------------------------------------------

double GridStep(double extent_m, int bits) { return extent_m > 0 ? std::ldexp(extent_m, -bits) : 0.0; }

Status QuantiseToGrid(std::span<const float> xyz, double step, std::vector<std::int32_t>* q) {
  if (!(step > 0) || !std::isfinite(step))
    return InvalidArgument("grid step " + std::to_string(step) + " is not positive");
  const double inv = 1.0 / step;
  q->resize(xyz.size());
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    const double v = std::round(double(xyz[i]) * inv);  // NaN fails the test below too
    if (!(std::abs(v) <= double(kMaxGridValue)))
      return InvalidArgument("vertex " + std::to_string(i / 3) + " coordinate " + std::to_string(xyz[i]) +
                             " m is not finite or beyond the grid (+-" + std::to_string(kMaxGridValue) + " steps of " +
                             std::to_string(step) + " m)");
    (*q)[i] = static_cast<std::int32_t>(v);
  }
  return Status::Ok();
}

void DequantiseGrid(std::span<const std::int32_t> q, double step, std::vector<float>* xyz) {
  xyz->resize(q.size());
  for (std::size_t i = 0; i < q.size(); ++i) (*xyz)[i] = static_cast<float>(double(q[i]) * step);
}

Status EncodeKeyframe(std::span<const std::int32_t> q, std::uint32_t num_vertices, const EncodeOptions& options,
                      EncodedFrame* out) {
  if (Status st = CheckCountAndSpeed(q.size(), "grid positions", "ints", num_vertices, options); !st.ok()) return st;
  if (Status st = CheckGrid(q, "keyframe"); !st.ok()) return st;
  return EncodeInt32Cloud(q, num_vertices, options, out);
}

Status EncodeDelta(std::span<const std::int32_t> q, std::span<const std::int32_t> prev1,
                   std::span<const std::int32_t> prev2, std::uint32_t num_vertices, const EncodeOptions& options,
                   EncodedFrame* out, int* order) {
  if (Status st = CheckCountAndSpeed(q.size(), "grid positions", "ints", num_vertices, options); !st.ok()) return st;
  if (prev1.size() != q.size() || (!prev2.empty() && prev2.size() != q.size()))
    return InvalidArgument("previous grids hold " + std::to_string(prev1.size()) + " / " +
                           std::to_string(prev2.size()) + " values, expected " + std::to_string(q.size()));
  if (Status st = CheckGrid(q, "delta frame"); !st.ok()) return st;
  if (Status st = CheckGrid(prev1, "previous frame"); !st.ok()) return st;
  if (Status st = CheckGrid(prev2, "frame before the previous"); !st.ok()) return st;
  std::vector<std::int32_t> r;
  Residual(1, q, prev1, prev2, &r);
  if (Status st = EncodeInt32Cloud(r, num_vertices, options, out); !st.ok()) return st;
  *order = 1;
  if (prev2.empty()) return Status::Ok();
  Residual(2, q, prev1, prev2, &r);
  EncodedFrame second;
  if (Status st = EncodeInt32Cloud(r, num_vertices, options, &second); !st.ok()) return st;
  if (second.bytes.size() < out->bytes.size()) {
    out->bytes.swap(second.bytes);
    *order = 2;
  }
  return Status::Ok();
}

Status DecodeKeyframe(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices,
                      std::vector<std::int32_t>* q) {
  if (Status st = DecodeInt32Cloud(bytes, expected_vertices, q); !st.ok()) return st;
  if (Status st = CheckGrid(*q, "decoded keyframe"); !st.ok()) return DataLoss(st.message());
  return Status::Ok();
}

Status DecodeDelta(std::span<const std::uint8_t> bytes, std::uint32_t expected_vertices, int order,
                   std::span<const std::int32_t> prev1, std::span<const std::int32_t> prev2,
                   std::vector<std::int32_t>* q) {
  if (order != 1 && order != 2) return DataLoss("delta frame of order " + std::to_string(order) + " (1 or 2 expected)");
  const std::size_t n3 = std::size_t(expected_vertices) * 3;
  if (prev1.size() != n3 || (order == 2 && prev2.size() != n3))
    return DataLoss("delta frame of order " + std::to_string(order) + " without " + (order == 2 ? "two" : "a") +
                    " previous frame" + (order == 2 ? "s" : "") + " of " + std::to_string(expected_vertices) +
                    " vertices");
  if (Status st = DecodeInt32Cloud(bytes, expected_vertices, q); !st.ok()) return st;
  std::int32_t* v = q->data();
  for (std::size_t i = 0; i < n3; ++i) {
    const std::int64_t x =
        order == 1 ? std::int64_t(v[i]) + prev1[i] : std::int64_t(v[i]) + 2 * std::int64_t(prev1[i]) - prev2[i];
    if (x > kMaxGridValue || x < -kMaxGridValue)
      return DataLoss("delta frame reconstructs vertex " + std::to_string(i / 3) + " beyond the grid (" +
                      std::to_string(x) + ")");
    v[i] = static_cast<std::int32_t>(x);
  }
  return Status::Ok();
}

Status FrameStreamDecoder::Start(FrameEncoding encoding, std::uint32_t num_vertices, double grid_step_m) {
  started_ = false;
  have_ = 0;
  last_range_ = 0;
  if (num_vertices == 0) return InvalidArgument("stream has 0 vertices per frame");
  if (encoding == FrameEncoding::kTemporalGrid) {
    if (!(grid_step_m > 0) || !std::isfinite(grid_step_m))
      return DataLoss("temporal-grid stream with grid step " + std::to_string(grid_step_m) + " m (must be > 0)");
  } else if (encoding == FrameEncoding::kEdgebreaker) {
    return DataLoss("edgebreaker frames lose the vertex order; cannot decode them to the topology's vertices");
  } else if (encoding != FrameEncoding::kSequentialPointCloud) {
    return DataLoss("unknown frame encoding " + std::to_string(int(encoding)));
  }
  encoding_ = encoding;
  num_vertices_ = num_vertices;
  step_ = grid_step_m;
  started_ = true;
  return Status::Ok();
}

Status FrameStreamDecoder::Decode(std::span<const std::uint8_t> bytes, bool keyframe, std::uint32_t delta_order,
                                  std::vector<float>* xyz) {
  if (!started_) return InvalidArgument("FrameStreamDecoder::Decode before Start");
  if (encoding_ == FrameEncoding::kSequentialPointCloud) {
    if (Status st = DecodePositions(bytes, num_vertices_, xyz); !st.ok()) return st;
    last_range_ = QuantisationRange(*xyz);
    return Status::Ok();
  }
  Status st;
  if (keyframe) {
    st = DecodeKeyframe(bytes, num_vertices_, &scratch_);
  } else {
    const int order = delta_order == 0 ? 1 : int(std::min<std::uint32_t>(delta_order, 1u << 20));
    if (have_ == 0) {
      st = DataLoss("delta frame before any keyframe (a stream starts with a keyframe)");
    } else if (order == 2 && have_ < 2) {
      st = DataLoss("second-order delta frame with only one frame decoded before it");
    } else {
      st = DecodeDelta(bytes, num_vertices_, order, last_[0],
                       have_ >= 2 ? std::span<const std::int32_t>(last_[1]) : std::span<const std::int32_t>(),
                       &scratch_);
    }
  }
  if (!st.ok()) {
    have_ = 0;  // the chain is broken: only a keyframe can restart it
    return st;
  }
  last_[1].swap(last_[0]);
  last_[0].swap(scratch_);
  have_ = std::min(have_ + 1, 2);
  DequantiseGrid(last_[0], step_, xyz);
  return Status::Ok();
}

double FrameStreamDecoder::ErrorBound(int bits) const {
  return encoding_ == FrameEncoding::kTemporalGrid ? step_ / 2 : MaxQuantisationError(last_range_, bits);
}

}  // namespace essgraph::codec
