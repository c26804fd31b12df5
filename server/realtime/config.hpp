// Settings of the real-time server: safety limits, output rates, scheduling. They come from the
// scene file's optional "server" section (see load_config) and from command-line flags.
#pragma once
#include <string>

namespace sbs::rt {

struct Config {
  double rate_hz = 1000;          // loop rate; one tick advances the world by 1 / rate_hz
  bool deterministic = false;     // one step per received pose instead of a fixed rate (replay)
  bool device_clock = false;      // --clock device: a pose's arrival starts the step at once (the
                                  // device's servo loop sets the rate); the clock steps only when
                                  // no pose came for device_timeout, so the watchdog still trips
  double device_timeout = 0.002;  // s: device clock, the longest wait for a pose before a step
  // --- multirate (--clock multirate): the body steps on a thread of its own every body_divisor
  // ticks, by that many periods, while each tick renders from the last body step's local
  // contact model (core.hpp) ---
  bool multirate = false;
  double body_divisor = 4;  // ticks a body step (a whole number, 1..64)
  // A body step that overran its period makes the next one cover the ticks it took (simulated
  // time keeps to the wall), up to max_body_divisor; off: the missed periods are skipped.
  bool body_catch_up = false;
  double max_body_divisor = 16;  // ticks: the longest step catching up may make
  bool multirate_hold = false;   // render the last body force held (no stiffness): comparison
  // N/m: the local model's stiffness is scaled to a trace of at most this, so the tick never
  // renders a stiffer spring.
  double max_model_stiffness = 20000;
  // --- safety (all in scene units: metres, newtons, seconds by default) ---
  double max_tool_speed = 2.0;         // a pose farther from the last accepted one than this
                                       // speed allows over the time between them is refused
  double quaternion_tolerance = 0.01;  // | |q| - 1 | above this: not a unit quaternion
  double max_force = 10.0;             // force magnitude is clamped to this
  double max_torque = 1.0;             // torque magnitude is clamped to this
  double max_force_rate = 500.0;       // N/s: bound on the rendered force change (per tick it
                                       // is max_force_rate / rate_hz); 0 = no bound
  double max_torque_rate = 50.0;       // N m/s, same for the torque; 0 = no bound
  double watchdog = 0.05;              // s without a valid pose before a tool's force is zero
                                       // (at once: no ramp)
  double ramp_down = 0.02;             // s: PAUSE and shutdown take the force to zero linearly
                                       // over this long (0: at once)
  // --- virtual coupling (Adams & Hannaford 1999) and passivity (Hannaford & Ryu 2002) ---
  double coupling_stiffness = 0;   // N/m between the device and the simulated tool; 0: none (the
                                   // tool is where the device is)
  double coupling_damping = 0;     // N s/m, in parallel with the spring
  double coupling_mass = 0.01;     // kg: the simulated tool's mass
  bool passivity_control = false;  // add damping whenever the observed energy would go negative
  // --- outputs ---
  double display_rate = 60;  // Hz: node positions (and topology when it changed)
  double status_rate = 10;   // Hz: server_status_t
  // --- scheduling ---
  bool realtime_priority = true;  // try SCHED_FIFO for the loop and I/O threads
  int priority = 80;              // SCHED_FIFO priority of the loop (the I/O thread gets 1 less)
  bool lock_memory = true;        // try mlockall
  bool phase_lock = true;         // slide the tick phase so poses arrive just before a tick
  double phase_lead = 250e-6;     // s: how long before a tick a pose should arrive
  double max_phase_step = 5e-6;   // s: the most one tick may move the phase
  // --- connection ---
  // The retry is a non-blocking TCP connect to the hub (microseconds on loopback), so a short
  // ceiling costs nothing and gets forces back within about reconnect_max of the hub's return.
  double reconnect_min = 0.002;  // s: first retry after the LCM connection is lost
  double reconnect_max = 0.01;   // s: retries back off (doubling) up to this
};

// A device preset ("device": NAME in the "server" section): the force clamp and the coupling of
// a class of device. Returns false for an unknown name.
bool apply_device_preset(const std::string& name, Config& cfg);

// Reads the "server" section of the scene file at scene_path into cfg; absent keys keep their
// value. Returns false with a message naming the file and the field on a bad value.
bool load_config(const std::string& scene_path, Config& cfg, std::string& error);

// Same from the JSON text of a whole scene (tests).
bool config_from_scene_text(const std::string& text, Config& cfg, std::string& error);

// Checks the values that main's flags or a caller set; false with a message naming the field.
bool validate_config(const Config& cfg, std::string& error);

}  // namespace sbs::rt
