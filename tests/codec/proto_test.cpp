// The essgraph.v1 wire contract: messages survive serialize/parse with every field value, oneofs and
// optional presence behave as documented, and a Frame's Draco payload decodes after the round trip.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "codec/frame_codec.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "essgraph/v1/essgraph.pb.h"

namespace {

namespace v1 = essgraph::v1;
using google::protobuf::util::MessageDifferencer;

template <class M>
M RoundTrip(const M& m) {
  std::string wire;
  EXPECT_TRUE(m.SerializeToString(&wire));
  M back;
  EXPECT_TRUE(back.ParseFromString(wire));
  return back;
}

v1::Header SampleHeader() {
  v1::Header h;
  for (std::uint32_t t : {0u, 1u, 2u, 2u, 1u, 3u}) h.add_triangles(t);
  h.set_vertex_count(4);
  h.set_fps(30.0);
  h.set_frame_count(90);
  h.set_plan_frames(120);
  h.set_first_index(30);
  auto* s0 = h.add_segments();
  s0->set_kind(v1::SEGMENT_KIND_ORIGINAL);
  s0->set_clip("walk");
  s0->set_label("walk");
  s0->set_first_frame(3);
  s0->set_last_frame(40);
  s0->set_frames(38);
  s0->set_start_index(0);
  auto* s1 = h.add_segments();
  s1->set_kind(v1::SEGMENT_KIND_TRANSITION);
  s1->set_clip("run");
  s1->set_label("run");
  s1->set_first_frame(40);
  s1->set_last_frame(171);
  s1->set_frames(8);
  s1->set_start_index(38);
  h.set_cost(12.5);
  h.set_cost_absolute(0.0375);
  h.set_path_error_mean_m(0.12);
  h.set_path_error_max_m(0.41);
  h.set_label_mismatch_frames(7);
  h.add_timing_error_frames(0.0);
  h.add_timing_error_frames(2.0);
  h.set_timing_error_max_frames(2.0);
  h.set_optimal(true);
  h.set_search_ms(18.25);
  h.set_expansions(12345);
  h.set_dataset("builtin");
  h.set_content_hash(0xfedcba9876543210ull);
  h.mutable_encoding()->set_quantization_bits(14);
  h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD);
  for (float v : {0.0f, 0.0f, 0.05f, 0.01f}) h.add_root_trajectory_xz(v);
  return h;
}

TEST(Proto, HeaderRoundTripKeepsEveryField) {
  const v1::Header h = SampleHeader();
  v1::SynthesizeResponse r;
  *r.mutable_header() = h;
  const v1::SynthesizeResponse back = RoundTrip(r);
  ASSERT_EQ(back.payload_case(), v1::SynthesizeResponse::kHeader);
  EXPECT_TRUE(MessageDifferencer::Equals(back.header(), h));
  const v1::Header& b = back.header();
  ASSERT_EQ(b.triangles_size(), 6);
  EXPECT_EQ(b.triangles(5), 3u);
  EXPECT_EQ(b.vertex_count(), 4u);
  EXPECT_EQ(b.fps(), 30.0);
  EXPECT_EQ(b.frame_count(), 90u);
  EXPECT_EQ(b.plan_frames(), 120u);
  EXPECT_EQ(b.first_index(), 30u);
  ASSERT_EQ(b.segments_size(), 2);
  EXPECT_EQ(b.segments(1).kind(), v1::SEGMENT_KIND_TRANSITION);
  EXPECT_EQ(b.segments(1).clip(), "run");
  EXPECT_EQ(b.segments(1).last_frame(), 171u);
  EXPECT_EQ(b.segments(1).start_index(), 38u);
  EXPECT_EQ(b.cost(), 12.5);
  EXPECT_EQ(b.path_error_max_m(), 0.41);
  EXPECT_EQ(b.label_mismatch_frames(), 7u);
  ASSERT_EQ(b.timing_error_frames_size(), 2);
  EXPECT_EQ(b.timing_error_frames(1), 2.0);
  EXPECT_TRUE(b.optimal());
  EXPECT_EQ(b.search_ms(), 18.25);
  EXPECT_EQ(b.content_hash(), 0xfedcba9876543210ull);
  EXPECT_EQ(b.encoding().quantization_bits(), 14u);
  ASSERT_EQ(b.root_trajectory_xz_size(), 4);
  EXPECT_EQ(b.root_trajectory_xz(2), 0.05f);
}

TEST(Proto, FrameRoundTripCarriesDecodableDraco) {
  std::vector<float> xyz;
  for (int i = 0; i < 50; ++i) {
    xyz.push_back(std::cos(0.3f * i));
    xyz.push_back(0.02f * i);
    xyz.push_back(std::sin(0.3f * i));
  }
  essgraph::codec::EncodedFrame enc;
  ASSERT_TRUE(essgraph::codec::EncodePositions(xyz, 50, {}, &enc).ok());

  v1::SynthesizeResponse r;
  v1::Frame* f = r.mutable_frame();
  f->set_index(41);
  f->set_draco(enc.bytes.data(), enc.bytes.size());
  f->mutable_placement()->set_yaw_rad(-1.25);
  f->mutable_placement()->set_x_m(3.5);
  f->mutable_placement()->set_z_m(-0.75);
  f->set_source_frame(171);
  f->set_blended(true);
  f->set_blend_from_frame(44);
  f->set_blend_weight(0.625f);

  const v1::SynthesizeResponse back = RoundTrip(r);
  ASSERT_EQ(back.payload_case(), v1::SynthesizeResponse::kFrame);
  EXPECT_TRUE(MessageDifferencer::Equals(back, r));
  const v1::Frame& b = back.frame();
  EXPECT_EQ(b.index(), 41u);
  ASSERT_TRUE(b.has_placement());
  EXPECT_EQ(b.placement().yaw_rad(), -1.25);
  EXPECT_EQ(b.placement().x_m(), 3.5);
  EXPECT_EQ(b.placement().z_m(), -0.75);
  EXPECT_EQ(b.source_frame(), 171u);
  EXPECT_TRUE(b.blended());
  EXPECT_EQ(b.blend_from_frame(), 44u);
  EXPECT_EQ(b.blend_weight(), 0.625f);

  const std::string& d = b.draco();
  std::vector<float> out;
  const auto st =
      essgraph::codec::DecodePositions(std::span(reinterpret_cast<const std::uint8_t*>(d.data()), d.size()), 50, &out);
  ASSERT_TRUE(st.ok()) << st.ToString();
  const double bound = essgraph::codec::MaxQuantisationError(essgraph::codec::QuantisationRange(xyz), 14);
  for (std::size_t i = 0; i < xyz.size(); ++i) EXPECT_LE(std::abs(out[i] - xyz[i]), bound);

  // A frame already in world space has no placement.
  v1::Frame world;
  world.set_index(0);
  EXPECT_FALSE(RoundTrip(world).has_placement());
}

TEST(Proto, TemporalGridFieldsRoundTrip) {
  // The encoding's numbers are part of the contract (codec::FrameEncoding mirrors them).
  EXPECT_EQ(int(v1::FRAME_ENCODING_TEMPORAL_GRID), 3);
  EXPECT_EQ(int(essgraph::codec::FrameEncoding::kTemporalGrid), int(v1::FRAME_ENCODING_TEMPORAL_GRID));
  EXPECT_EQ(int(essgraph::codec::FrameEncoding::kSequentialPointCloud), int(v1::FRAME_ENCODING_SEQUENTIAL_POINT_CLOUD));
  v1::Header h = SampleHeader();
  h.mutable_encoding()->set_encoding(v1::FRAME_ENCODING_TEMPORAL_GRID);
  h.mutable_encoding()->set_keyframe_interval(30);
  h.set_grid_step_m(0x1p-13);
  const v1::Header hb = RoundTrip(h);
  EXPECT_EQ(hb.encoding().encoding(), v1::FRAME_ENCODING_TEMPORAL_GRID);
  EXPECT_EQ(hb.encoding().keyframe_interval(), 30u);
  EXPECT_EQ(hb.grid_step_m(), 0x1p-13);

  const std::vector<std::int32_t> q0 = {0, 1, 2, 3, 4, 5}, q1 = {1, 1, 2, 4, 4, 5};
  essgraph::codec::EncodedFrame key, delta;
  int order = 0;
  ASSERT_TRUE(essgraph::codec::EncodeKeyframe(q0, 2, {}, &key).ok());
  ASSERT_TRUE(essgraph::codec::EncodeDelta(q1, q0, {}, 2, {}, &delta, &order).ok());
  v1::Frame k, d;
  k.set_index(0);
  k.set_draco(key.bytes.data(), key.bytes.size());
  k.set_keyframe(true);
  d.set_index(1);
  d.set_draco(delta.bytes.data(), delta.bytes.size());
  d.set_delta_order(std::uint32_t(order));
  const v1::Frame kb = RoundTrip(k), db = RoundTrip(d);
  EXPECT_TRUE(kb.keyframe());
  EXPECT_EQ(kb.delta_order(), 0u);
  EXPECT_FALSE(db.keyframe());
  EXPECT_EQ(db.delta_order(), 1u);
  // Frame.index and Frame.draco still come first on the wire (essgraph-load reads them without parsing).
  v1::SynthesizeResponse r;
  *r.mutable_frame() = d;
  std::string wire;
  ASSERT_TRUE(r.SerializeToString(&wire));
  ASSERT_GT(wire.size(), 4u);
  EXPECT_EQ(std::uint8_t(wire[0]), 0x12);  // SynthesizeResponse.frame
  essgraph::codec::FrameStreamDecoder dec;
  ASSERT_TRUE(dec.Start(essgraph::codec::FrameEncoding(hb.encoding().encoding()), 2, hb.grid_step_m()).ok());
  std::vector<float> xyz;
  for (const v1::Frame* f : {&kb, &db}) {
    const std::string& bytes = f->draco();
    ASSERT_TRUE(dec.Decode(std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()), f->keyframe(),
                           f->delta_order(), &xyz)
                    .ok());
  }
  EXPECT_TRUE(std::equal(q1.begin(), q1.end(), dec.grid().begin(), dec.grid().end()));
  EXPECT_EQ(xyz[3], float(4 * 0x1p-13));
}

TEST(Proto, RequestOneofsAndOptionalPresence) {
  v1::SynthesizeRequest req;
  req.set_dataset("builtin");
  v1::PathConstraint* path = req.mutable_path();
  for (double z : {0.0, 4.0}) {
    v1::Vec3* p = path->add_points();
    p->set_z(z);
  }
  auto* b = path->add_behaviours();
  b->set_label("walk");
  b->set_from_m(0);
  b->set_to_m(4);
  path->set_speed_mps(1.5);
  req.mutable_encoding()->set_quantization_bits(11);
  req.set_search_budget_ms(500);
  v1::SynthesizeRequest back = RoundTrip(req);
  EXPECT_TRUE(MessageDifferencer::Equals(back, req));
  EXPECT_EQ(back.constraint_case(), v1::SynthesizeRequest::kPath);
  EXPECT_FALSE(back.has_range());  // absent: every frame
  EXPECT_EQ(back.path().points(1).z(), 4.0);
  EXPECT_EQ(back.encoding().encoding(), v1::FRAME_ENCODING_UNSPECIFIED);  // the server's default

  // Setting the pose constraint replaces the path (oneof); tolerance presence is visible.
  v1::PoseConstraint* poses = req.mutable_poses();
  EXPECT_EQ(req.constraint_case(), v1::SynthesizeRequest::kPoses);
  auto* t0 = poses->add_poses();
  t0->set_frame(20);
  t0->set_time_s(0.0);
  auto* t1 = poses->add_poses();
  t1->mutable_mesh()->set_format(v1::MESH_FORMAT_OBJ);
  t1->mutable_mesh()->set_content("v 0 0 0\n");
  t1->set_time_s(4.5);
  req.mutable_range()->set_first(10);
  back = RoundTrip(req);
  EXPECT_EQ(back.constraint_case(), v1::SynthesizeRequest::kPoses);
  EXPECT_FALSE(back.poses().has_tolerance_s());  // absent: 0.1 s, the JSON default
  EXPECT_EQ(back.poses().poses(0).target_case(), v1::PoseTarget::kFrame);
  EXPECT_EQ(back.poses().poses(1).target_case(), v1::PoseTarget::kMesh);
  EXPECT_EQ(back.poses().poses(1).mesh().content(), "v 0 0 0\n");
  ASSERT_TRUE(back.has_range());
  EXPECT_EQ(back.range().first(), 10u);
  EXPECT_EQ(back.range().count(), 0u);
  poses->set_tolerance_s(0.0);  // explicitly zero is distinguishable from absent
  back = RoundTrip(req);
  ASSERT_TRUE(back.poses().has_tolerance_s());
  EXPECT_EQ(back.poses().tolerance_s(), 0.0);
}

TEST(Proto, DatasetAndStatsMessages) {
  v1::ListDatasetsResponse list;
  v1::DatasetInfo* ds = list.add_datasets();
  ds->set_name("builtin");
  ds->set_vertex_count(4002);
  ds->set_triangle_count(8000);
  ds->set_frame_count(600);
  ds->set_content_hash(42);
  ds->mutable_graph_status()->set_state(v1::GRAPH_STATE_BUILDING);
  ds->mutable_graph_status()->set_progress(0.25f);
  ds->mutable_graph_status()->set_message("distance matrix");
  v1::ClipInfo* c = ds->add_clips();
  c->set_name("walk");
  c->set_frames(60);
  c->set_fps(30);
  c->add_labels("walk");
  c->add_labels("locomotion");
  c->set_cyclic(true);
  EXPECT_TRUE(MessageDifferencer::Equals(RoundTrip(list), list));
  EXPECT_EQ(RoundTrip(list).datasets(0).clips(0).labels(1), "locomotion");

  v1::GetDatasetResponse get;
  *get.mutable_dataset() = *ds;
  get.mutable_graph()->set_nodes(600);
  get.mutable_graph()->set_edges(9000);
  get.mutable_graph()->set_scc_count(1);
  get.mutable_baseline()->set_edges(1200);
  get.mutable_params()->set_alpha_relative(0.005);
  get.set_baseline_cost_ratio(1.7);
  EXPECT_TRUE(MessageDifferencer::Equals(RoundTrip(get), get));

  v1::GetServerStatsResponse stats;
  stats.set_resident_memory_bytes(123456789);
  stats.set_open_streams(64);
  stats.set_streams_total(1000);
  stats.set_frames_total(300000);
  EXPECT_TRUE(MessageDifferencer::Equals(RoundTrip(stats), stats));
}

TEST(Proto, ServiceHasTheDocumentedMethods) {
  const auto* service = v1::Header::descriptor()->file()->FindServiceByName("EssGraph");
  ASSERT_NE(service, nullptr);
  EXPECT_EQ(service->full_name(), "essgraph.v1.EssGraph");
  EXPECT_STREQ(v1::EssGraph::service_full_name(), "essgraph.v1.EssGraph");
  const auto* synth = service->FindMethodByName("Synthesize");
  ASSERT_NE(synth, nullptr);
  EXPECT_TRUE(synth->server_streaming());
  EXPECT_FALSE(synth->client_streaming());
  for (const char* name : {"ListDatasets", "GetDataset", "GetServerStats"}) {
    const auto* m = service->FindMethodByName(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_FALSE(m->server_streaming()) << name;
  }
  // Every enum's zero value is *_UNSPECIFIED.
  for (const auto* e : {v1::GraphState_descriptor(), v1::FrameEncoding_descriptor(), v1::SegmentKind_descriptor(),
                        v1::MeshFormat_descriptor()}) {
    ASSERT_NE(e->FindValueByNumber(0), nullptr);
    EXPECT_NE(e->FindValueByNumber(0)->name().find("UNSPECIFIED"), std::string::npos) << e->name();
  }
}

}  // namespace
