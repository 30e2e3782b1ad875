// The servo motion law, exactly as arpa/motion.py states it (integer microseconds, 20 ms frames):
// a move from start to target lasts T = max(requested, max_j ceil(|target_j - start_j| * 1000 / speed_j))
// ms, and at the k-th frame after the command every joint is at start + delta * min(20 k, T) / T,
// the division truncating toward zero. All joints of one move therefore arrive together.
#ifndef ARPA_MOTION_H
#define ARPA_MOTION_H

#include <stdint.h>

#include "config.h"

#define MOTION_FRAME_MS 20

struct Motion {
  int16_t current[N_JOINTS];   // pulse widths of the latest frame (us)
  int16_t start[N_JOINTS];
  int16_t target[N_JOINTS];
  uint16_t speed[N_JOINTS];    // speed limits (us per second), used when a move starts
  uint32_t duration_ms;
  uint32_t elapsed_ms;
};

void motion_init(Motion &m, const uint16_t home[N_JOINTS], const uint16_t speed[N_JOINTS]);
// Duration (ms) a move from the current pulses to target would take.
uint32_t motion_duration(const Motion &m, const int16_t target[N_JOINTS], uint32_t requested_ms);
// Start a coordinated move from the current pulses; returns its duration in ms.
uint32_t motion_move(Motion &m, const int16_t target[N_JOINTS], uint32_t requested_ms);
// Hold where the joints are now.
void motion_stop(Motion &m);
bool motion_moving(const Motion &m);
uint32_t motion_remaining_ms(const Motion &m);
// Advance one 20 ms frame; m.current then holds the pulse widths for that frame.
void motion_frame(Motion &m);

#endif
