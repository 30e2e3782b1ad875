#include "motion.h"

void motion_init(Motion &m, const uint16_t home[N_JOINTS], const uint16_t speed[N_JOINTS]) {
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    m.current[j] = m.start[j] = m.target[j] = (int16_t)home[j];
    m.speed[j] = speed[j];
  }
  m.duration_ms = 0;
  m.elapsed_ms = 0;
}

uint32_t motion_duration(const Motion &m, const int16_t target[N_JOINTS], uint32_t requested_ms) {
  uint32_t duration = requested_ms;
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    int32_t delta = (int32_t)target[j] - m.current[j];
    uint32_t mag = (uint32_t)(delta < 0 ? -delta : delta);
    uint32_t need = (mag * 1000UL + m.speed[j] - 1) / m.speed[j];  // ceil
    if (need > duration) {
      duration = need;
    }
  }
  return duration;
}

uint32_t motion_move(Motion &m, const int16_t target[N_JOINTS], uint32_t requested_ms) {
  m.duration_ms = motion_duration(m, target, requested_ms);
  m.elapsed_ms = 0;
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    m.start[j] = m.current[j];
    m.target[j] = target[j];
  }
  return m.duration_ms;
}

void motion_stop(Motion &m) {
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    m.start[j] = m.target[j] = m.current[j];
  }
  m.duration_ms = 0;
  m.elapsed_ms = 0;
}

bool motion_moving(const Motion &m) {
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    if (m.current[j] != m.target[j]) {
      return true;
    }
  }
  return false;
}

uint32_t motion_remaining_ms(const Motion &m) {
  if (!motion_moving(m) || m.elapsed_ms >= m.duration_ms) {
    return 0;
  }
  return m.duration_ms - m.elapsed_ms;
}

void motion_frame(Motion &m) {
  if (!motion_moving(m)) {
    return;
  }
  m.elapsed_ms += MOTION_FRAME_MS;
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    if (m.duration_ms == 0 || m.elapsed_ms >= m.duration_ms) {
      m.current[j] = m.target[j];
    } else {
      int32_t delta = (int32_t)m.target[j] - m.start[j];
      // C division truncates toward zero, as arpa.motion.pulses_at does.
      m.current[j] = (int16_t)(m.start[j] + delta * (int32_t)m.elapsed_ms / (int32_t)m.duration_ms);
    }
  }
}
