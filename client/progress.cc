#include "client/progress.h"

#include <unistd.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace discern::client {

std::string FormatProgressBar(const ProgressState& state,
                              const ProgressOptions& options) {
  const int width = std::max(1, options.bar_width);
  std::string bar(width, '.');
  if (options.total_frames > 0) {
    const int filled =
        std::clamp(static_cast<int>(static_cast<int64_t>(state.frames_done) *
                                    width / options.total_frames),
                   0, width);
    std::fill(bar.begin(), bar.begin() + filled, '#');
  } else {
    bar[state.frames_done % width] = '#';
  }
  std::string total =
      options.total_frames > 0 ? absl::StrCat("/", options.total_frames) : "";
  std::string out =
      absl::StrFormat("[%s] %4d%s  %5.1f fps  %6.1f ms", bar, state.frames_done,
                      total, state.fps, state.latency_ms);
  if (state.dropped > 0)
    absl::StrAppend(&out, absl::StrFormat("  %d dropped", state.dropped));
  return out;
}

std::string FormatProgressLine(const ProgressState& state,
                               const ProgressOptions& options) {
  std::string total =
      options.total_frames > 0 ? absl::StrCat("/", options.total_frames) : "";
  std::string out = absl::StrFormat(
      "frame %d%s id=%s latency=%.1fms fps=%.1f dropped=%d", state.frames_done,
      total, state.frame_id, state.latency_ms, state.fps, state.dropped);
  if (!state.detail.empty()) absl::StrAppend(&out, " ", state.detail);
  return out;
}

bool IsTerminal(std::FILE* stream) { return ::isatty(::fileno(stream)) == 1; }

void Progress::Update(const ProgressState& state) {
  if (options_.tty) {
    out_ << '\r' << FormatProgressBar(state, options_) << "\033[K"
         << std::flush;
    drawn_ = true;
  } else {
    out_ << FormatProgressLine(state, options_) << '\n' << std::flush;
  }
}

void Progress::Finish() {
  if (options_.tty && drawn_) out_ << '\n' << std::flush;
  drawn_ = false;
}

}  // namespace discern::client
