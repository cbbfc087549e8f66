// Which time step of a playing object is due (thesis 3.14): pure arithmetic on the wall
// clock, no locks (the session keeps one under its mutex).
#pragma once

#include <chrono>

namespace rs {

struct Playback {
  using Clock = std::chrono::steady_clock;
  int object = 0, first = 0, last = 0, startStep = 0;
  double rate = 1.0;  // steps per second
  bool loop = true;
  bool skip = true;  // by the wall clock since `started` (steps dropped); false: every step, at most `rate` per second
  Clock::time_point started, shownAt;
  int shown = -1;  // the step of the last frame rendered; -1: none yet
  // The step due at `now`; *next (if given) is when it changes; *ended: the last step of
  // a playback that does not loop.
  int due(Clock::time_point now, Clock::time_point* next, bool* ended) const;
};

}  // namespace rs
