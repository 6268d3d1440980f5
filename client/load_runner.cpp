#include "load_runner.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <sys/resource.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <queue>
#include <random>
#include <sstream>
#include <thread>

#include "client_common.h"
#include "codec/frame_codec.h"
#include "continuity.h"
#include "essgraph/v1/essgraph.grpc.pb.h"
#include "frame_decode.h"
#include "frame_output.h"
#include "steer_geometry.h"

namespace essgraph::load {
namespace {

namespace v1 = essgraph::v1;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
Clock::duration FromSeconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

const std::string kSynthesizeMethod = "/essgraph.v1.EssGraph/Synthesize";
const std::string kDriveMethod = "/essgraph.v1.EssGraph/Drive";

// A header carries the whole topology; same bound as essgraph-client.
constexpr int kMaxMessageBytes = 256 << 20;

/// Runs closures at given times on one thread (stream starts, paced reads). Never blocks a caller.
class Scheduler {
 public:
  using Fn = std::function<void()>;
  Scheduler() : thread_([this] { Loop(); }) {}
  ~Scheduler() { Stop(); }
  void At(Clock::time_point t, Fn fn) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      q_.push(Item{t, seq_++, std::move(fn)});
    }
    cv_.notify_one();
  }
  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return;
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }

 private:
  struct Item {
    Clock::time_point t;
    std::uint64_t seq;
    Fn fn;
    bool operator>(const Item& o) const { return t != o.t ? t > o.t : seq > o.seq; }
  };
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    while (true) {
      if (stop_) return;
      if (q_.empty()) {
        cv_.wait(lock);
        continue;
      }
      const Clock::time_point t = q_.top().t;
      if (Clock::now() < t) {
        cv_.wait_until(lock, t);
        continue;
      }
      Fn fn = std::move(const_cast<Item&>(q_.top()).fn);
      q_.pop();
      lock.unlock();
      fn();
      lock.lock();
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q_;
  std::uint64_t seq_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

class StreamCall;

/// One of the C concurrent stream slots. Its streams run one after the other, so `stats` is touched by
/// one stream at a time (hand-over through the scheduler's mutex); `current` is guarded by `mu`.
struct Slot {
  std::uint32_t id = 0;
  bool slow = false;
  std::mt19937_64 rng;
  GroupStats stats;
  GroupStats warm;  ///< what happened before --warmup ended (not reported)
  std::mutex mu;
  StreamCall* current = nullptr;
  std::atomic<bool> waiting{false};  ///< a start is scheduled for a later --rate arrival
};

std::int64_t ReadVmRss(std::int64_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) {
      std::istringstream s(line.substr(6));
      std::int64_t kb = -1;
      s >> kb;
      return kb < 0 ? -1 : kb * 1024;
    }
  return -1;
}

/// utime + stime of a process, seconds (-1 when unreadable).
double ReadProcessCpu(std::int64_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t close = all.rfind(')');
  if (close == std::string::npos) return -1;
  std::istringstream s(all.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  // Fields after the name: state(3) ... utime(14) stime(15).
  for (int i = 3; i <= 15 && s >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return double(utime + stime) / double(sysconf(_SC_CLK_TCK));
}

/// Busy seconds of the whole machine (all CPUs, /proc/stat): to tell other load from ours.
double MachineBusyCpu() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  unsigned long long user = 0, nice = 0, system = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  in >> cpu >> user >> nice >> system >> idle >> iowait >> irq >> softirq >> steal;
  if (cpu != "cpu") return -1;
  return double(user + nice + system + irq + softirq + steal) / double(sysconf(_SC_CLK_TCK));
}

double SelfCpu() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::uint32_t SelfThreads() {
  std::error_code ec;
  std::uint32_t n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/self/task", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec))
    ++n;
  return n;
}

class Runner {
 public:
  Runner(const LoadOptions& opt, const std::vector<RequestTemplate>& templates)
      : opt_(opt), templates_(templates), pick_(MakeWeights(templates)) {}

  grpc::Status Run(LoadResult* out);

  // Used by StreamCall.
  const LoadOptions& opt() const { return opt_; }
  grpc::GenericStub* StubFor(const Slot& s) { return stubs_[s.id % stubs_.size()].get(); }
  Scheduler& scheduler() { return *sched_; }
  bool stopping() const { return stopping_.load(); }
  Clock::time_point measure_from() const { return measure_from_; }
  void CountFrame() { frames_.fetch_add(1, std::memory_order_relaxed); }
  void StreamEnded(Slot* slot, bool failed);

 private:
  static std::discrete_distribution<std::size_t> MakeWeights(const std::vector<RequestTemplate>& t) {
    std::vector<double> w;
    for (const RequestTemplate& r : t) w.push_back(r.weight);
    return std::discrete_distribution<std::size_t>(w.begin(), w.end());
  }
  grpc::Status Connect();
  ServerProbe Probe();
  void StartNext(Slot* slot);
  void Launch(Slot* slot);
  void SlotFinished();
  void SampleLoop();

  const LoadOptions& opt_;
  const std::vector<RequestTemplate>& templates_;
  std::discrete_distribution<std::size_t> pick_;
  std::vector<std::shared_ptr<grpc::Channel>> channels_;
  std::vector<std::unique_ptr<grpc::GenericStub>> stubs_;  // one per connection
  std::vector<grpc::ByteBuffer> requests_;                 // the templates, serialized once
  std::unique_ptr<v1::EssGraph::Stub> stats_stub_;         // its own connection: never queued behind streams
  std::vector<std::unique_ptr<Slot>> slots_;
  std::unique_ptr<Scheduler> sched_;

  Clock::time_point t0_, measure_from_;
  std::atomic<bool> stopping_{false};
  std::atomic<std::uint64_t> issued_{0}, frames_{0}, finished_{0}, failed_{0};
  std::mutex rate_mu_;
  Clock::time_point next_arrival_;

  std::mutex done_mu_;
  std::condition_variable done_cv_;
  std::uint32_t active_slots_ = 0;

  std::mutex sample_mu_;
  std::condition_variable sample_cv_;
  bool sampling_done_ = false;
  std::vector<TimelineSample> timeline_;
  std::int64_t rss_max_ = -1;
};

/// The parts of a Frame message a load run needs, read from the first bytes of its serialized
/// SynthesizeResponse without parsing (or copying) the Draco payload: SynthesizeResponse.frame (field 2)
/// holds Frame.index (field 1, varint; absent when 0) then Frame.draco (field 2, bytes), which protobuf
/// serializes in field-number order. False when the bytes do not look like that (then parse fully).
struct FramePrefix {
  std::uint32_t index = 0;
  std::uint64_t draco_bytes = 0;
};

bool ReadVarint(const std::uint8_t*& p, const std::uint8_t* end, std::uint64_t* v) {
  *v = 0;
  for (int shift = 0; shift < 64 && p < end; shift += 7) {
    const std::uint8_t b = *p++;
    *v |= std::uint64_t(b & 0x7F) << shift;
    if (!(b & 0x80)) return true;
  }
  return false;
}

bool ParseFramePrefix(const std::uint8_t* p, const std::uint8_t* end, FramePrefix* out) {
  std::uint64_t v = 0;
  if (p >= end || *p++ != 0x12) return false;  // SynthesizeResponse.frame, length-delimited
  if (!ReadVarint(p, end, &v)) return false;   // Frame length
  if (p < end && *p == 0x08) {                 // Frame.index
    ++p;
    if (!ReadVarint(p, end, &v) || v > 0xFFFFFFFFull) return false;
    out->index = static_cast<std::uint32_t>(v);
  }
  if (p >= end || *p++ != 0x12) return false;  // Frame.draco
  if (!ReadVarint(p, end, &v)) return false;
  out->draco_bytes = v;
  return true;
}

/// Steering state of a --steer-every stream (touched only from OnReadDone, which runs one at a time).
struct Steering {
  v1::SynthesizeRequest start;                 ///< the opening request (its path is the template of every command)
  double every_s = 0;                          ///< seconds of stream time between commands
  double next_s = 0;                           ///< stream time of the next command
  bool done = false;                           ///< no further command (what remains of the path is too short)
  bool awaiting = false;                       ///< a command is sent and its SteerResult has not come
  std::optional<std::uint32_t> takes_over_at;  ///< accepted, its first frame not yet received
  Clock::time_point sent_at;
  std::uint32_t next_id = 1;  ///< command_id of the next command
  client::RootHistory roots;
  std::optional<client::FloorPoint> last_root;
  double travelled_m = 0;  ///< horizontal length of the roots received
  double heading = 0;      ///< the last heading computed (the fallback when standing)
  client::ContinuityTracker continuity;
};

/// Paths shorter than this are not worth a command: steering stops and the stream plays out.
constexpr double kMinSteerPathM = 2;
/// A command turns by a uniform angle of this size (radians), to the left or right at random.
constexpr double kMinTurnRad = M_PI / 6, kMaxTurnRad = M_PI / 2;

/// One Synthesize stream (or, with --steer-every, one Drive stream), as a generic call (grpc::ByteBuffer
/// in and out: Synthesize is server streaming on the wire, and a bidi reactor that writes its one
/// request and half-closes speaks it exactly; Drive is bidi). The header is parsed; frames are counted
/// from their first bytes unless --decode or steering; other messages (plan updates, steer results) are
/// parsed.
///
/// Holds: one for the duration of Start() (it touches the context after StartCall) and one for reads,
/// released when no further read will be started; reads of a slow reader are started from the
/// scheduler thread, outside any reaction, which is what holds are for. Writes of a Drive stream go one
/// at a time from a queue (OnReadDone enqueues, OnWriteDone starts the next).
class StreamCall final : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  StreamCall(Runner* runner, Slot* slot, const grpc::ByteBuffer& request, const std::string& dataset,
             std::optional<std::int64_t> cancel_at, std::unique_ptr<Steering> steering = nullptr)
      : runner_(runner), slot_(slot), request_(request), cancel_at_(cancel_at), steering_(std::move(steering)) {
    if (slot_->slow) period_ = FromSeconds(1.0 / runner_->opt().slow_fps);
    ctx_.AddMetadata(client::kDatasetHeader, dataset);
  }

  void Start() {
    ctx_.set_deadline(std::chrono::system_clock::now() +
                      std::chrono::duration_cast<std::chrono::system_clock::duration>(
                          std::chrono::duration<double>(runner_->opt().deadline_s)));
    runner_->StubFor(*slot_)->PrepareBidiStreamingCall(&ctx_, steering_ ? kDriveMethod : kSynthesizeMethod,
                                                       grpc::StubOptions(), this);
    AddMultipleHolds(2);
    bool stop = false;
    {
      std::lock_guard<std::mutex> lock(slot_->mu);
      slot_->current = this;
      stop = runner_->stopping();
    }
    t_start_ = Clock::now();
    measured_ = t_start_ >= runner_->measure_from();
    ++Stream().started;
    read_requested_ = t_start_;
    if (steering_) {
      v1::DriveRequest first;
      *first.mutable_start() = steering_->start;
      Write(first);
    } else {
      StartWriteLast(&request_, grpc::WriteOptions());
    }
    StartRead(&buf_);
    StartCall();
    if (stop) {
      CancelAtEnd();
    } else if (cancel_at_ && *cancel_at_ < 0) {
      intent_cancel_ = true;
      ctx_.TryCancel();
    }
    RemoveHold();  // the Start() hold
  }

  /// From the runner at the end of --duration (under slot->mu, so the call is alive).
  void CancelAtEnd() {
    end_cancel_ = true;
    ctx_.TryCancel();
  }

  void OnReadDone(bool ok) override {
    if (!ok) return ReleaseReadHold();
    const Clock::time_point now = Clock::now();
    GroupStats& st = FrameStats(now);
    const std::size_t size = buf_.Length();
    st.bytes += size;
    if (!got_header_) {
      if (!Parse() || !msg_.has_header()) return Abort("the stream did not start with a header");
      got_header_ = true;
      Stream().header.Add(Ms(now - t_start_));
      const v1::Header& h = msg_.header();
      Stream().plan.Add(h.search_ms());
      frame_count_ = h.frame_count();
      first_index_ = h.first_index();
      live_ = h.live();
      fps_ = h.fps();
      if (steering_ && !(fps_ > 0)) return Abort("header: fps is not positive");
      if (Decoding() && (frame_count_ > 0 || live_)) {
        if (grpc::Status ds = client::StartDecoder(decoder_, h); !ds.ok()) return Abort(ds.error_message());
      }
      if (cancel_at_ && *cancel_at_ == 0) return CancelOnPurpose();
      last_read_ = now;
      return Read(now);
    }
    FramePrefix f;
    const bool full = Decoding() || !Prefix(&f);
    if (full) {
      if (!Parse()) return Abort("a bad message after " + std::to_string(frames_) + " frames");
      if (msg_.has_header()) return Abort("a second header after " + std::to_string(frames_) + " frames");
      if (!msg_.has_frame()) {  // a plan update, a steer result, or a payload this client does not know
        if (msg_.has_steer() && steering_) OnSteer(msg_.steer(), st);
        read_requested_ = now;  // not a frame: read on at once, whatever the pace
        StartRead(&buf_);
        return;
      }
      f.index = msg_.frame().index();
      f.draco_bytes = msg_.frame().draco().size();
    }
    buf_.Clear();
    st.payload_bytes += f.draco_bytes;
    ++st.frames;
    runner_->CountFrame();
    if (frames_ == 0) {
      Stream().ttff.Add(Ms(now - t_start_));
      first_frame_at_ = now;
    } else {
      st.gap.Add(Ms(now - last_frame_at_));
    }
    st.wait.Add(Ms(now - read_requested_));
    last_frame_at_ = now;
    if (f.index != first_index_ + frames_)
      return Abort("frame index " + std::to_string(f.index) + ", expected " + std::to_string(first_index_ + frames_));
    ++frames_;
    if (!live_ && frames_ > frame_count_) return Abort("more frames than the header announced");
    if (Decoding()) {
      if (grpc::Status ds = client::DecodeFrame(decoder_, msg_.frame(), &xyz_); !ds.ok())
        return Abort(ds.error_message());
      ++st.decoded;
      if (steering_) OnSteeredFrame(msg_.frame(), st, now);
    }
    if (cancel_at_ && *cancel_at_ > 0 && frames_ >= std::uint64_t(*cancel_at_)) return CancelOnPurpose();
    Read(now);
  }

  void OnWriteDone(bool ok) override {
    if (!steering_) return;  // Synthesize: the one request (StartWriteLast), not from the queue
    grpc::ByteBuffer* next = nullptr;
    bool half_close = false;
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      writes_.pop_front();
      if (!ok) {  // the call is over: nothing more will be written
        writes_.clear();
        return;
      }
      if (!writes_.empty()) {
        next = &writes_.front();
      } else if (half_close_) {
        half_close_ = false;
        half_close = true;
      }
    }
    if (next)
      StartWrite(next);
    else if (half_close)
      StartWritesDone();
  }

  void OnDone(const grpc::Status& s) override {
    {
      std::lock_guard<std::mutex> lock(slot_->mu);
      slot_->current = nullptr;
    }
    GroupStats& st = Stream();
    bool failed = false;
    auto fail = [&](const std::string& code, const std::string& message) {
      st.fail_time.Add(Ms(Clock::now() - t_start_));
      ++st.failed[code];
      st.failed_example.emplace(code, message);
      failed = true;
    };
    if (!protocol_error_.empty()) {
      fail("DATA_LOSS", protocol_error_);
    } else if (s.ok()) {
      if (got_header_ && (live_ || frames_ == frame_count_))
        ++st.ok;
      else if (!got_header_)
        fail("DATA_LOSS", "the stream ended without a header");
      else
        fail("DATA_LOSS",
             "received " + std::to_string(frames_) + " frames, the header announced " + std::to_string(frame_count_));
    } else if (s.error_code() == grpc::StatusCode::CANCELLED && intent_cancel_) {
      ++st.cancelled;
    } else if (s.error_code() == grpc::StatusCode::CANCELLED && end_cancel_) {
      ++st.interrupted;
    } else {
      fail(client::StatusCodeName(s.error_code()), s.error_message());
    }
    if (frames_ >= 10) {
      const double span = Seconds(last_frame_at_ - first_frame_at_);
      if (span > 0) st.stream_fps.push_back(static_cast<float>(double(frames_ - 1) / span));
    }
    if (steering_) {
      const client::ContinuityReport c = steering_->continuity.Evaluate();
      for (const client::TakeoverStep& t : c.takeovers) st.takeovers_checked += t.measured ? 1 : 0;
      st.continuity_failures += c.failures;
    }
    Runner* runner = runner_;
    Slot* slot = slot_;
    delete this;
    runner->StreamEnded(slot, failed);
  }

 private:
  bool Decoding() const { return runner_->opt().decode || steering_ != nullptr; }

  /// Queues a Drive message (its write starts at once when none is in flight). gRPC calls are made
  /// outside write_mu_: the queue's front stays where it is until its OnWriteDone pops it.
  void Write(const v1::DriveRequest& req) {
    grpc::ByteBuffer bb;
    bool own = false;
    (void)grpc::SerializationTraits<v1::DriveRequest>::Serialize(req, &bb, &own);
    grpc::ByteBuffer* start = nullptr;
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      writes_.push_back(std::move(bb));
      if (writes_.size() == 1) start = &writes_.front();
    }
    if (start) StartWrite(start);
  }

  /// No command will follow: half-close once the queue is empty.
  void HalfClose() {
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      if (!writes_.empty()) {
        half_close_ = true;
        return;
      }
    }
    StartWritesDone();
  }

  void OnSteer(const v1::SteerResult& r, GroupStats& st) {
    Steering& s = *steering_;
    s.awaiting = false;
    if (!r.accepted()) {
      ++st.steers_refused;
      return;
    }
    s.continuity.MarkTakeover(r.takes_over_at());
    if (frames_ > 0 && first_index_ + frames_ - 1 >= r.takes_over_at()) {  // its frame is here already
      st.steer.Add(Ms(Clock::now() - s.sent_at));
      s.takes_over_at.reset();
    } else {
      s.takes_over_at = r.takes_over_at();
    }
  }

  /// A decoded frame of a steered stream (xyz_ in local coordinates): placed, measured, and maybe the
  /// moment of the next command.
  void OnSteeredFrame(const v1::Frame& frame, GroupStats& st, Clock::time_point now) {
    Steering& s = *steering_;
    if (frame.has_placement()) client::ApplyPlacement(frame.placement(), xyz_);
    s.continuity.AddFrame(frame.index(), xyz_);
    const client::FloorPoint root = client::Centroid(xyz_);
    if (s.last_root) s.travelled_m += std::hypot(root.x - s.last_root->x, root.z - s.last_root->z);
    s.last_root = root;
    s.roots.Add(root);
    if (s.takes_over_at && frame.index() >= *s.takes_over_at) {
      st.steer.Add(Ms(now - s.sent_at));
      s.takes_over_at.reset();
    }
    const double t = (frame.index() + 1) / fps_;
    if (s.done || s.awaiting || s.takes_over_at || t < s.next_s) return;
    const double remaining = PathLength(s.start.path()) - s.travelled_m;
    if (remaining < kMinSteerPathM) {
      s.done = true;
      HalfClose();
      return;
    }
    const std::vector<client::FloorPoint> roots = s.roots.Points();
    const client::CharacterFrame cf = client::FrameFromRoots(roots, s.heading);
    s.heading = cf.yaw;
    std::uniform_real_distribution<double> angle(kMinTurnRad, kMaxTurnRad);
    const double turn = (slot_->rng() & 1 ? 1 : -1) * angle(slot_->rng);
    v1::DriveRequest req;
    *req.mutable_path() = SteerPath(s.start.path(), s.travelled_m, cf, turn, kMinSteerPathM);
    req.set_command_id(s.next_id++);
    s.awaiting = true;
    s.sent_at = Clock::now();
    s.next_s = t + s.every_s;
    ++st.steers;
    Write(req);
  }

  void Read(Clock::time_point now) {
    if (!slot_->slow) {
      read_requested_ = now;
      StartRead(&buf_);
      return;
    }
    // A reader at R frames/s: read k+1 one period after read k, or at once when frame k came late.
    const Clock::time_point due = std::max(now, frames_ == 0 ? now : last_read_ + period_);
    last_read_ = due;
    if (due - now < std::chrono::microseconds(200)) {
      read_requested_ = now;
      StartRead(&buf_);
      return;
    }
    runner_->scheduler().At(due, [this] {
      read_requested_ = Clock::now();
      StartRead(&buf_);
    });
  }
  /// The whole message into msg_ (consumes buf_).
  bool Parse() {
    msg_.Clear();
    return grpc::SerializationTraits<v1::SynthesizeResponse>::Deserialize(&buf_, &msg_).ok();
  }
  /// Frame index and payload size from the first bytes of buf_ (no copy of the payload).
  bool Prefix(FramePrefix* f) {
    slices_.clear();
    if (!buf_.Dump(&slices_).ok() || slices_.empty()) return false;
    std::uint8_t head[24];
    std::size_t n = 0;
    for (const grpc::Slice& sl : slices_) {
      const std::size_t take = std::min(sizeof head - n, sl.size());
      std::memcpy(head + n, sl.begin(), take);
      n += take;
      if (n == sizeof head) break;
    }
    return ParseFramePrefix(head, head + n, f);
  }
  /// Stream-level figures (outcome, TTFF) count when the stream started after --warmup; frame-level
  /// ones (frames, bytes, gaps) when the frame arrived after it.
  GroupStats& Stream() { return measured_ ? slot_->stats : slot_->warm; }
  GroupStats& FrameStats(Clock::time_point now) { return now >= runner_->measure_from() ? slot_->stats : slot_->warm; }
  void CancelOnPurpose() {
    intent_cancel_ = true;
    ctx_.TryCancel();
    ReleaseReadHold();
  }
  void Abort(std::string why) {
    protocol_error_ = std::move(why);
    ctx_.TryCancel();
    ReleaseReadHold();
  }
  void ReleaseReadHold() {
    if (!read_hold_released_.exchange(true)) RemoveHold();
  }

  Runner* runner_;
  Slot* slot_;
  grpc::ByteBuffer request_, buf_;
  std::vector<grpc::Slice> slices_;
  std::optional<std::int64_t> cancel_at_;
  grpc::ClientContext ctx_;
  v1::SynthesizeResponse msg_;
  Clock::duration period_{};
  Clock::time_point t_start_, read_requested_, first_frame_at_, last_frame_at_, last_read_;
  bool got_header_ = false, measured_ = true;
  std::uint32_t frame_count_ = 0, first_index_ = 0;
  std::uint64_t frames_ = 0;
  std::atomic<bool> intent_cancel_{false}, end_cancel_{false}, read_hold_released_{false};
  std::string protocol_error_;
  codec::FrameStreamDecoder decoder_;  // --decode, --steer-every: the stream's decoder (keyframes and deltas)
  std::vector<float> xyz_;
  bool live_ = false;  // header.live: frame_count unknown, frames counted to the end
  double fps_ = 0;
  std::unique_ptr<Steering> steering_;   // --steer-every: a Drive stream
  std::mutex write_mu_;                  // guards writes_ and half_close_ (OnReadDone and OnWriteDone may overlap)
  std::deque<grpc::ByteBuffer> writes_;  // Drive messages; the front one is in flight
  bool half_close_ = false;
};

grpc::Status Runner::Connect() {
  for (std::uint32_t i = 0; i <= opt_.connections; ++i) {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(kMaxMessageBytes);
    args.SetMaxSendMessageSize(kMaxMessageBytes);
    // A local subchannel pool plus a distinct argument: K channels really are K TCP connections.
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetInt("essgraph.load.connection", static_cast<int>(i));
    if (opt_.window_kb > 0 && i < opt_.connections) {
      // A fixed, small receive window: the server can only be window_kb ahead of a slow reader (plus
      // the socket buffers), as with a constrained client; by default gRPC grows the window (BDP
      // probing) and a whole clip (2-3 MB) fits in it on loopback.
      args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
      args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, static_cast<int>(opt_.window_kb * 1024));
    }
    auto ch = client::MakeChannel(opt_.server, opt_.security, args);
    if (!ch->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10)))
      return client::Error(grpc::StatusCode::UNAVAILABLE, "cannot connect to " + opt_.server + " within 10 s");
    if (i == opt_.connections) {
      stats_stub_ = v1::EssGraph::NewStub(ch);
    } else {
      stubs_.push_back(std::make_unique<grpc::GenericStub>(ch));
    }
    channels_.push_back(std::move(ch));
  }
  return grpc::Status::OK;
}

ServerProbe Runner::Probe() {
  ServerProbe p;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetServerStatsResponse r;
  if (stats_stub_->GetServerStats(&ctx, v1::GetServerStatsRequest(), &r).ok()) {
    p.rss_bytes = static_cast<std::int64_t>(r.resident_memory_bytes());
    p.open_streams = r.open_streams();
    p.max_streams = r.max_streams();
    p.streams_total = static_cast<std::int64_t>(r.streams_total());
    p.encode_cache_bytes = static_cast<std::int64_t>(r.encode_cache_bytes());
  }
  if (opt_.server_pid > 0) {
    p.rss_bytes = ReadVmRss(opt_.server_pid);
    p.cpu_s = ReadProcessCpu(opt_.server_pid);
  }
  return p;
}

void Runner::StartNext(Slot* slot) {
  if (stopping_ || (opt_.requests > 0 && issued_.fetch_add(1) >= opt_.requests)) return SlotFinished();
  if (opt_.rate > 0) {
    const Clock::time_point now = Clock::now();
    Clock::time_point t;
    {
      std::lock_guard<std::mutex> lock(rate_mu_);
      t = std::max(now, next_arrival_);
      next_arrival_ = t + FromSeconds(1.0 / opt_.rate);
    }
    if (t > now) {
      slot->waiting = true;
      sched_->At(t, [this, slot] {
        if (!slot->waiting.exchange(false)) return;  // the end of the run already finished this slot
        if (stopping_) return SlotFinished();
        Launch(slot);
      });
      return;
    }
  }
  Launch(slot);
}

/// The heading (CharacterFrame::yaw) of a path's first segment: a steered stream's fallback heading.
double StartHeading(const v1::PathConstraint& p) {
  std::vector<double> xyz(p.points_xyz().begin(), p.points_xyz().end());
  for (const v1::Vec3& v : p.points()) xyz.insert(xyz.end(), {v.x(), v.y(), v.z()});
  for (std::size_t i = 3; i + 2 < xyz.size(); i += 3)
    if (std::hypot(xyz[i] - xyz[0], xyz[i + 2] - xyz[2]) > 1e-6)
      return std::atan2(xyz[i] - xyz[0], xyz[i + 2] - xyz[2]);
  return 0;
}

void Runner::Launch(Slot* slot) {
  std::optional<std::int64_t> cancel_at;
  if (opt_.cancel_after >= 0 && std::uniform_real_distribution<double>(0, 1)(slot->rng) < opt_.cancel_fraction) {
    cancel_at = opt_.cancel_random ? std::uniform_int_distribution<std::int64_t>(-1, opt_.cancel_after)(slot->rng)
                                   : opt_.cancel_after;
  }
  const std::size_t k = pick_(slot->rng);
  if (!opt_.vary && !opt_.steer_every_s) {
    (new StreamCall(this, slot, requests_[k], templates_[k].request.dataset(), cancel_at))->Start();
    return;
  }
  v1::SynthesizeRequest req = templates_[k].request;
  if (opt_.vary) {
    std::uniform_real_distribution<double> u(0, 1);
    const double u1 = u(slot->rng), u2 = u(slot->rng), u3 = u(slot->rng);
    req = VaryRequest(templates_[k].request, u1, u2, u3);
  }
  if (opt_.steer_every_s) {
    auto steering = std::make_unique<Steering>();
    steering->start = req;
    steering->start.set_live(true);
    steering->every_s = *opt_.steer_every_s;
    steering->next_s = *opt_.steer_every_s;
    steering->heading = StartHeading(req.path());
    (new StreamCall(this, slot, grpc::ByteBuffer(), req.dataset(), cancel_at, std::move(steering)))->Start();
    return;
  }
  grpc::ByteBuffer bb;
  bool own = false;
  (void)grpc::SerializationTraits<v1::SynthesizeRequest>::Serialize(req, &bb, &own);
  (new StreamCall(this, slot, bb, req.dataset(), cancel_at))->Start();
}

void Runner::StreamEnded(Slot* slot, bool failed) {
  finished_.fetch_add(1);
  if (failed) failed_.fetch_add(1);
  // Never start the next call from inside a reaction: hand it to the scheduler (after --backoff-ms
  // when this one failed).
  const Clock::duration pause = failed ? FromSeconds(opt_.backoff_ms / 1000.0) : Clock::duration::zero();
  sched_->At(Clock::now() + pause, [this, slot] { StartNext(slot); });
}

void Runner::SlotFinished() {
  std::lock_guard<std::mutex> lock(done_mu_);
  --active_slots_;
  done_cv_.notify_all();
}

void Runner::SampleLoop() {
  std::unique_lock<std::mutex> lock(sample_mu_);
  for (int k = 1;; ++k) {
    if (sample_cv_.wait_until(lock, t0_ + FromSeconds(k * opt_.sample_interval_s), [this] { return sampling_done_; }))
      return;
    lock.unlock();
    const ServerProbe p = Probe();
    TimelineSample s;
    s.t_s = Seconds(Clock::now() - t0_);
    s.frames = frames_.load();
    s.finished = finished_.load();
    s.failed = failed_.load();
    s.rss_bytes = p.rss_bytes;
    s.open_streams = p.open_streams;
    s.encode_cache_bytes = p.encode_cache_bytes;
    lock.lock();
    timeline_.push_back(s);
    rss_max_ = std::max(rss_max_, p.rss_bytes);
  }
}

grpc::Status Runner::Run(LoadResult* out) {
  if (grpc::Status st = Connect(); !st.ok()) return st;
  out->options = opt_;
  for (const RequestTemplate& t : templates_) {
    out->templates.push_back(t.label);
    grpc::ByteBuffer bb;
    bool own = false;
    if (grpc::Status st = grpc::SerializationTraits<v1::SynthesizeRequest>::Serialize(t.request, &bb, &own); !st.ok())
      return st;
    requests_.push_back(std::move(bb));
  }
  out->start = Probe();
  out->rss_source = opt_.server_pid > 0 ? "pid" : out->start.rss_bytes >= 0 ? "stats" : "none";
  rss_max_ = out->start.rss_bytes;

  for (std::uint32_t i = 0; i < opt_.concurrency; ++i) {
    auto s = std::make_unique<Slot>();
    s->id = i;
    s->slow = i < opt_.slow_readers;
    s->rng.seed(opt_.seed * 0x9E3779B97F4A7C15ull + i);
    slots_.push_back(std::move(s));
  }
  active_slots_ = opt_.concurrency;
  sched_ = std::make_unique<Scheduler>();
  double cpu0 = SelfCpu();
  double machine0 = MachineBusyCpu();
  t0_ = Clock::now();
  measure_from_ = t0_ + FromSeconds(opt_.warmup_s);
  next_arrival_ = t0_;
  std::thread sampler([this] { SampleLoop(); });
  for (std::uint32_t i = 0; i < opt_.concurrency; ++i) {
    Slot* s = slots_[i].get();
    sched_->At(t0_ + FromSeconds(opt_.ramp_s * i / opt_.concurrency), [this, s] { StartNext(s); });
  }

  Clock::time_point t_stop;
  {
    std::unique_lock<std::mutex> lock(done_mu_);
    const bool timed = opt_.duration_s > 0;
    const Clock::time_point end = t0_ + FromSeconds(timed ? opt_.warmup_s + opt_.duration_s : 0);
    if (opt_.warmup_s > 0) {
      // The CPU figures cover the measured window only.
      done_cv_.wait_until(lock, measure_from_, [this] { return active_slots_ == 0; });
      cpu0 = SelfCpu();
      machine0 = MachineBusyCpu();
      if (opt_.server_pid > 0) out->start.cpu_s = ReadProcessCpu(opt_.server_pid);
    }
    if (timed)
      done_cv_.wait_until(lock, end, [this] { return active_slots_ == 0; });
    else
      done_cv_.wait(lock, [this] { return active_slots_ == 0; });
    t_stop = Clock::now();
    stopping_ = true;
    if (opt_.server_pid > 0 && out->start.cpu_s >= 0)
      out->server_cpu_s = ReadProcessCpu(opt_.server_pid) - out->start.cpu_s;
    if (machine0 >= 0) out->machine_cpu_s = MachineBusyCpu() - machine0;
    out->client_cpu_s = SelfCpu() - cpu0;
    lock.unlock();
    for (auto& s : slots_) {
      std::lock_guard<std::mutex> slot_lock(s->mu);
      if (s->current) s->current->CancelAtEnd();
    }
    for (auto& s : slots_)
      if (s->waiting.exchange(false)) SlotFinished();  // waiting for a --rate arrival: nothing to cancel
    lock.lock();
    done_cv_.wait(lock, [this] { return active_slots_ == 0; });
  }
  out->elapsed_s = std::max(0.0, Seconds(t_stop - measure_from_));
  {
    std::lock_guard<std::mutex> lock(sample_mu_);
    sampling_done_ = true;
  }
  sample_cv_.notify_all();
  sampler.join();
  sched_->Stop();
  out->client_threads = SelfThreads();
  out->machine_cpus = static_cast<std::uint32_t>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));

  // Let the server notice the cancellations before the end probe.
  const Clock::time_point settle_end = Clock::now() + FromSeconds(opt_.settle_s);
  ServerProbe end = Probe();
  while (end.open_streams > std::max<std::int64_t>(out->start.open_streams, 0) && Clock::now() < settle_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    end = Probe();
  }
  out->end = end;
  out->rss_max_bytes = std::max({rss_max_, end.rss_bytes, out->start.rss_bytes});
  out->timeline = std::move(timeline_);
  for (auto& s : slots_) (s->slow ? out->slow : out->normal).Merge(s->stats);
  return grpc::Status::OK;
}

}  // namespace

grpc::Status RunLoad(const LoadOptions& opt, const std::vector<RequestTemplate>& templates, LoadResult* out) {
  Runner runner(opt, templates);
  return runner.Run(out);
}

}  // namespace essgraph::load
