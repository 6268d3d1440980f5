// Progress of long work on stderr, for people and for logs: on a terminal a bar redrawn in place; when
// stderr is not a terminal (a log file, a Kubernetes Job, CI) one plain line per tenth of the work, so
// that long work is never silent. Both show counts and the time left. Header-only (essgraph::base):
// the offline tool and the thin clients share it.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace essgraph {

class Progress {
 public:
  /// `what` names the work ("distances", "frames"); `out` is where it goes (stderr).
  explicit Progress(std::string what, std::FILE* out = stderr)
      : what_(std::move(what)), out_(out), tty_(isatty(fileno(out)) != 0) {}
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// `done` of `total` units after `elapsed_s` seconds (negative: unknown, no time left shown); `extra`
  /// is appended ("12.3 MB").
  void update(std::uint64_t done, std::uint64_t total, double elapsed_s = -1, const std::string& extra = {}) {
    if (total == 0) return;
    if (done > total) done = total;
    const double frac = double(done) / double(total);
    std::string eta;
    if (elapsed_s > 0 && done > 0 && done < total) {
      char buf[48];
      std::snprintf(buf, sizeof buf, " ETA %.0f s", elapsed_s * double(total - done) / double(done));
      eta = buf;
    }
    const std::string tail = extra.empty() ? eta : eta + " " + extra;
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * frac);
      std::fprintf(out_, "\r%-16s [%s%s] %5.1f%% %llu/%llu%s   ", what_.c_str(), std::string(filled, '#').c_str(),
                   std::string(kWidth - filled, '.').c_str(), 100.0 * frac, static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total), tail.c_str());
      active_ = true;
      return;
    }
    const int tenth = static_cast<int>(10 * frac);
    if (tenth == last_tenth_) return;
    last_tenth_ = tenth;
    std::fprintf(out_, "%s: %llu/%llu (%d%%)%s\n", what_.c_str(), static_cast<unsigned long long>(done),
                 static_cast<unsigned long long>(total), 10 * tenth, tail.c_str());
    std::fflush(out_);
  }
  /// A new stage of the same work: ends the current bar and starts counting again.
  void set_label(const std::string& what) {
    if (what == what_) return;
    finish();
    what_ = what;
    last_tenth_ = -1;
  }
  /// Ends the bar's line on a terminal (called by the destructor too).
  void finish() {
    if (active_) std::fprintf(out_, "\n");
    active_ = false;
  }

 private:
  std::string what_;
  std::FILE* out_;
  bool tty_;
  bool active_ = false;
  int last_tenth_ = -1;
};

}  // namespace essgraph
