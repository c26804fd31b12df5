#include "realtime/config.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace sbs::rt {

namespace {

using nlohmann::json;

struct NumberKey {
  const char* name;
  double Config::*field;
  double lo, hi;  // accepted closed range
};
struct BoolKey {
  const char* name;
  bool Config::*field;
};

// Every key of the "server" section, with its accepted range: the one list both the parser and
// the validator read.
const NumberKey kNumbers[] = {
    {"max_tool_speed", &Config::max_tool_speed, 1e-6, 1e6},
    {"quaternion_tolerance", &Config::quaternion_tolerance, 0, 0.5},
    {"max_force", &Config::max_force, 1e-9, 1e9},
    {"max_torque", &Config::max_torque, 1e-9, 1e9},
    {"max_force_rate", &Config::max_force_rate, 0, 1e12},
    {"max_torque_rate", &Config::max_torque_rate, 0, 1e12},
    {"watchdog", &Config::watchdog, 1e-4, 3600},
    {"display_rate", &Config::display_rate, 0.1, 1000},
    {"status_rate", &Config::status_rate, 0.1, 1000},
    {"phase_lead", &Config::phase_lead, 0, 1},
    {"max_phase_step", &Config::max_phase_step, 0, 1e-3},
    {"reconnect_min", &Config::reconnect_min, 1e-3, 60},
    {"reconnect_max", &Config::reconnect_max, 1e-3, 600},
    {"device_timeout", &Config::device_timeout, 1e-4, 1},
    {"ramp_down", &Config::ramp_down, 0, 1},
    {"coupling_stiffness", &Config::coupling_stiffness, 0, 1e7},
    {"coupling_damping", &Config::coupling_damping, 0, 1e5},
    {"coupling_mass", &Config::coupling_mass, 1e-6, 100},
    {"body_divisor", &Config::body_divisor, 1, 64},
    {"max_body_divisor", &Config::max_body_divisor, 1, 64},
    {"max_model_stiffness", &Config::max_model_stiffness, 0, 1e9},
};
const BoolKey kBools[] = {
    {"realtime_priority", &Config::realtime_priority},
    {"lock_memory", &Config::lock_memory},
    {"phase_lock", &Config::phase_lock},
    {"passivity_control", &Config::passivity_control},
    {"multirate", &Config::multirate},
    {"multirate_hold", &Config::multirate_hold},
    {"body_catch_up", &Config::body_catch_up},
};

// Device classes by their data sheets' peak force and the stiffness they render stably: the
// coupling spring is set to that stiffness (Adams & Hannaford 1999: the coupling bounds the
// impedance the device is asked to show), with a damping ratio of 0.5 on the default 10 g tool.
struct Preset {
  const char* name;
  double max_force, stiffness, damping;
};
const Preset kPresets[] = {
    {"touch", 3.3, 400, 2.0},    // desktop pen devices (3D Systems Touch class): 3.3 N, 400 N/m
    {"omega", 12.0, 5000, 7.0},  // parallel-linkage devices (Force Dimension omega class)
};

std::string show(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool parse_section(const json& root, Config& cfg, std::string& error) {
  if (!root.is_object() || !root.contains("server")) return true;
  const json& s = root["server"];
  if (!s.is_object()) {
    error = "server must be an object";
    return false;
  }
  for (auto it = s.begin(); it != s.end(); ++it) {
    const std::string& key = it.key();
    const std::string field = "server." + key;
    bool known = false;
    for (const NumberKey& k : kNumbers) {
      if (key != k.name) continue;
      known = true;
      if (!it->is_number() || !std::isfinite(it->get<double>())) {
        error = field + " must be a finite number";
        return false;
      }
      cfg.*k.field = it->get<double>();
    }
    for (const BoolKey& k : kBools) {
      if (key != k.name) continue;
      known = true;
      if (!it->is_boolean()) {
        error = field + " must be true or false";
        return false;
      }
      cfg.*k.field = it->get<bool>();
    }
    if (key == "device") {
      known = true;
      if (!it->is_string() || !apply_device_preset(it->get<std::string>(), cfg)) {
        error = field + " must be one of \"touch\", \"omega\"";
        return false;
      }
    }
    if (key == "priority") {
      known = true;
      if (!it->is_number_integer()) {
        error = field + " must be an integer";
        return false;
      }
      const long long p = it->get<long long>();
      cfg.priority = p < 0 || p > 1000 ? -1 : int(p);
    }
    if (!known) {
      error = field + " is not a known field";
      return false;
    }
  }
  return validate_config(cfg, error);
}

}  // namespace

bool apply_device_preset(const std::string& name, Config& cfg) {
  for (const Preset& p : kPresets) {
    if (name != p.name) continue;
    cfg.max_force = p.max_force;
    cfg.coupling_stiffness = p.stiffness;
    cfg.coupling_damping = p.damping;
    return true;
  }
  return false;
}

bool validate_config(const Config& cfg, std::string& error) {
  if (!(cfg.rate_hz >= 1 && cfg.rate_hz <= 100000)) {
    error = "rate " + show(cfg.rate_hz) + " Hz must be in 1..100000";
    return false;
  }
  for (const NumberKey& k : kNumbers) {
    const double v = cfg.*k.field;
    if (!(v >= k.lo && v <= k.hi)) {
      error = std::string("server.") + k.name + " = " + show(v) + " must be in " + show(k.lo) +
              ".." + show(k.hi);
      return false;
    }
  }
  if (cfg.priority < 2 || cfg.priority > 99) {  // the I/O thread runs one below the loop
    error = "server.priority = " + std::to_string(cfg.priority) + " must be in 2..99";
    return false;
  }
  if (cfg.body_divisor != std::floor(cfg.body_divisor)) {
    error = "server.body_divisor = " + show(cfg.body_divisor) + " must be a whole number of ticks";
    return false;
  }
  if (cfg.max_body_divisor != std::floor(cfg.max_body_divisor) ||
      cfg.max_body_divisor < cfg.body_divisor) {
    error = "server.max_body_divisor = " + show(cfg.max_body_divisor) +
            " must be a whole number of ticks, >= server.body_divisor = " + show(cfg.body_divisor);
    return false;
  }
  if (cfg.multirate && cfg.device_clock) {
    error = "server.multirate: the device clock steps on each pose; it cannot run multirate";
    return false;
  }
  if (cfg.reconnect_max < cfg.reconnect_min) {
    error = "server.reconnect_max = " + show(cfg.reconnect_max) +
            " must be >= server.reconnect_min = " + show(cfg.reconnect_min);
    return false;
  }
  return true;
}

bool config_from_scene_text(const std::string& text, Config& cfg, std::string& error) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    error = std::string("not valid JSON: ") + e.what();
    return false;
  }
  return parse_section(root, cfg, error);
}

bool load_config(const std::string& scene_path, Config& cfg, std::string& error) {
  std::ifstream in(scene_path);
  if (!in) {
    error = "cannot open scene file " + scene_path;
    return false;
  }
  std::stringstream text;
  text << in.rdbuf();
  if (!config_from_scene_text(text.str(), cfg, error)) {
    error = scene_path + ": " + error;
    return false;
  }
  return true;
}

}  // namespace sbs::rt
