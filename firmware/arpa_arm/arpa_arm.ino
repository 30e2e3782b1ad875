// ARPA arm firmware for the Arduino Mega 2560: five hobby servos on pins 2..6, driven with 1 us
// resolution, time-based coordinated speed limiting, firmware-enforced pulse limits, and a line protocol
// at 115200 baud (firmware/PROTOCOL.md). At power-up every servo goes to its home pulse (config.h).
//
// Open this folder in the Arduino IDE (board "Arduino Mega or Mega 2560") and upload, or build it with
// `make -C firmware` (see firmware/README.md). No library to install: ArpaServo is in this folder.
#include "ArpaServo.h"
#include "config.h"
#include "motion.h"
#include "protocol.h"

ArpaServo servos[N_JOINTS];
ArmState state;
LineReader line;
char reply[REPLY_MAX];
uint32_t latched_frame = 0;  // the servo driver's frame count when we last computed a frame

// Milliseconds since power-up, counted in servo frames.
uint32_t now_ms() {
  return ArpaServo::frameCount() * (uint32_t)MOTION_FRAME_MS;
}

// Write the motion's current pulse widths; the driver sends them from the next frame on.
void write_servos() {
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    servos[j].writeMicroseconds(state.motion.current[j]);
  }
}

void setup() {
  arm_state_init(state);
  line_reader_init(line);
  // Home before attach, so the very first pulse on every pin is the home pulse.
  for (uint8_t j = 0; j < N_JOINTS; j++) {
    servos[j].writeMicroseconds(HOME_US[j]);
    servos[j].attach(SERVO_PINS[j], HARD_MIN_US[j], HARD_MAX_US[j]);
  }
  Serial.begin(ARPA_BAUD);
  Serial.print(F("READY " ARPA_FW_NAME " fw=" ARPA_FW_VERSION " joints="));
  Serial.print(N_JOINTS);
  Serial.print(F(" proto="));
  Serial.println(ARPA_PROTOCOL_VERSION);
  // The servo frames are our clock (20 ms each), so Timer0's millis() interrupt is switched off: it was
  // the main cause of pulses coming a few us late. Do not use millis()/delay() in this sketch.
  TIMSK0 &= ~_BV(TOIE0);
  state.last_command_ms = now_ms();
}

void loop() {
  // Once per 20 ms frame: the driver has just latched the widths for this frame, so compute the next.
  uint32_t frame = ArpaServo::frameCount();
  if (frame != latched_frame) {
    latched_frame = frame;
    motion_frame(state.motion);
    write_servos();
    state.next_frame = frame + 2;  // frame + 1 now holds these widths; a new move changes the one after
  }
  while (Serial.available() > 0) {
    if (line_reader_feed(line, (uint8_t)Serial.read())) {
      handle_line(state, line, now_ms(), reply);
      line_reader_init(line);
      if (reply[0]) {
        Serial.print(reply);
        Serial.print(F("\r\n"));
      }
      break;  // one command per pass, so frames are never late
    }
  }
  watchdog_check(state, now_ms());
}
