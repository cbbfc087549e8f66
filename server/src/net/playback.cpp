#include "net/playback.h"

#include <cmath>

namespace rs {

int Playback::due(Clock::time_point now, Clock::time_point* next, bool* ended) const {
  const int count = last - first + 1;
  if (ended) *ended = false;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  int64_t pos;  // steps after `first`, before wrapping
  if (shown < 0) {
    pos = startStep - first;
    if (next) *next = now;
  } else if (skip) {  // by the wall clock since the start
    const int64_t k = int64_t(std::floor(std::chrono::duration<double>(now - started).count() * rate));
    pos = int64_t(startStep - first) + k;
    if (next) *next = started + (k + 1) * period;
  } else {  // every step, at most `rate` per second
    if (now < shownAt + period) {
      if (next) *next = shownAt + period;
      return shown;
    }
    pos = int64_t(shown - first) + 1;
    if (next) *next = now;
  }
  if (!loop && pos >= count - 1) {
    if (ended) *ended = true;
    return last;
  }
  return first + int(pos % count);
}

}  // namespace rs
