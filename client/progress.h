// File: client/progress.h
//
// Progress of a stream on the terminal: on a tty one bar redrawn in place
// ("\r"), with frames done, fps and latency; otherwise (a pipe, a log file, a
// test) one plain line per frame, so that logs stay readable.
//
//   Progress progress(std::cout, {.total_frames = 100, .tty =
//   IsTerminal(stdout)}); progress.Update({.frames_done = 1, .fps = 9.5,
//   .latency_ms = 41.0, .detail = "12 structures"}); progress.Finish();

#ifndef DISCERN_CLIENT_PROGRESS_H_
#define DISCERN_CLIENT_PROGRESS_H_

#include <cstdio>
#include <ostream>
#include <string>

namespace discern::client {

struct ProgressOptions {
  int total_frames = -1;  // -1 when unknown (a looping stream)
  bool tty = false;       // redraw one bar in place rather than printing lines
  int bar_width = 30;     // characters of the bar; >= 1
};

struct ProgressState {
  int frames_done = 0;
  double fps = 0.0;         // results per second so far
  double latency_ms = 0.0;  // of the last result
  int dropped = 0;          // frames the server dropped so far
  std::string frame_id;     // of the last result
  std::string
      detail;  // free text for the plain line ("12 structures, best 0.93")
};

// "[#########.....................]  30/100  9.8 fps  45.1 ms" (the bar is a
// spinner position when the total is unknown).
std::string FormatProgressBar(const ProgressState& state,
                              const ProgressOptions& options);

// "frame 30/100 id=learn3 latency=45.1ms fps=9.8 dropped=0 12 structures".
std::string FormatProgressLine(const ProgressState& state,
                               const ProgressOptions& options);

// True when `stream` is a terminal.
bool IsTerminal(std::FILE* stream);

class Progress {
 public:
  Progress(std::ostream& out, const ProgressOptions& options)
      : out_(out), options_(options) {}
  void Update(const ProgressState& state);
  // Ends the bar's line (tty only).
  void Finish();

 private:
  std::ostream& out_;
  ProgressOptions options_;
  bool drawn_ = false;
};

}  // namespace discern::client

#endif  // DISCERN_CLIENT_PROGRESS_H_
