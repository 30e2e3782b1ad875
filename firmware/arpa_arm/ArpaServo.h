// ArpaServo: a hobby-servo driver with the Arduino Servo library's interface and 1 us resolution.
//
// Same conventions as Arduino's Servo on the Mega: Timer5, one pulse per attached servo in turn, a
// 20 ms frame, write(0..180 deg) maps to 544..2400 us. Differences: writeMicroseconds() takes effect
// at the start of the next 20 ms frame for all servos together, so a set of writes made between two
// frames is never split across a frame; frameCount() tells the caller when a new frame has begun.
#ifndef ARPA_SERVO_H
#define ARPA_SERVO_H

#include <Arduino.h>

#define ARPA_SERVO_MAX 8             // 8 x 2400 us still fits in one 20 ms frame
#define ARPA_SERVO_MIN_US 544        // Arduino's defaults for 0 and 180 degrees
#define ARPA_SERVO_MAX_US 2400
#define ARPA_SERVO_FRAME_US 20000U

class ArpaServo {
public:
  ArpaServo();
  // Start sending pulses on pin; min_us/max_us clamp every later write. Returns the channel or 255.
  uint8_t attach(uint8_t pin, uint16_t min_us = ARPA_SERVO_MIN_US, uint16_t max_us = ARPA_SERVO_MAX_US);
  void detach();
  // Degrees 0..180 (mapped to min..max) or, for values >= 544, microseconds, as Arduino's write().
  void write(int value);
  void writeMicroseconds(int us);
  int read();                        // degrees
  int readMicroseconds();
  bool attached();
  // Number of frames whose pulse widths have been latched since the first attach (frame 0 = first).
  static uint32_t frameCount();

private:
  uint8_t channel_;
  uint16_t min_us_;
  uint16_t max_us_;
};

#endif
