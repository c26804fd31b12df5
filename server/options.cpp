#include "options.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sbs {

namespace {
void usage(FILE* to) {
  std::fprintf(to,
               "usage: softbreak-server --scene FILE (--offline | --lcm-url URL) [options]\n"
               "  --scene FILE      scene file (JSON): body, world, anchors, tools, duration\n"
               "  --offline         run the scene as fast as possible and print a JSON summary\n"
               "  --lcm-url URL     real-time mode: trade poses for forces over LCM at this URL\n"
               "  --rate HZ         real-time loop rate (default 1000)\n"
               "  --clock MODE      fixed (default): steps on the loop's own deadlines; device:\n"
               "                    a pose's arrival starts the step at once (the device's servo\n"
               "                    loop sets the rate), the clock steps only when poses stop;\n"
               "                    multirate: the body steps on a thread of its own every N\n"
               "                    ticks and each tick renders a local model of the contact\n"
               "  --body-divisor N  multirate: ticks per body step, 1..64 (default 4)\n"
               "  --body-catch-up   multirate: a body step that overran makes the next one cover\n"
               "                    the ticks it took (up to max_body_divisor), not skip them\n"
               "  --deterministic   real-time mode without a clock: each received pose advances\n"
               "                    exactly one step (replaying a log gives identical forces)\n"
               "  --dump DIR        write numbered PNG frames of the body into DIR\n"
               "  --dump-every N    steps (offline) or ticks (real time) between frames (10)\n"
               "  --vtk DIR         offline: write VTU frames and DIR/body.pvd for ParaView\n"
               "  --vtk-every N     steps between VTU frames (10)\n");
}
bool parse_number(const char* text, double* out) {
  char* end = nullptr;
  *out = std::strtod(text, &end);
  return end != text && *end == '\0';
}
}  // namespace

int parse_options(int argc, char** argv, Options& o, bool* exit_now) {
  *exit_now = false;
  auto bad = [&](const char* what, const char* arg) {
    std::fprintf(stderr, "softbreak-server: %s '%s'\n", what, arg);
    usage(stderr);
    *exit_now = true;
    return 2;
  };
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const bool has_value = i + 1 < argc;
    double v = 0;
    if (!std::strcmp(a, "--offline")) {
      o.offline = true;
    } else if (!std::strcmp(a, "--deterministic")) {
      o.deterministic = true;
    } else if (!std::strcmp(a, "--clock") && has_value) {
      const char* c = argv[++i];
      o.device_clock = o.multirate = false;
      if (!std::strcmp(c, "device"))
        o.device_clock = true;
      else if (!std::strcmp(c, "multirate"))
        o.multirate = true;
      else if (std::strcmp(c, "fixed"))
        return bad("--clock must be fixed, device or multirate, got", c);
    } else if (!std::strcmp(a, "--body-catch-up")) {
      o.body_catch_up = true;
    } else if (!std::strcmp(a, "--body-divisor") && has_value) {
      if (!parse_number(argv[++i], &v) || !(v >= 1 && v <= 64) || v != double(int(v)))
        return bad("--body-divisor must be a whole number in 1..64, got", argv[i]);
      o.body_divisor = int(v);
    } else if (!std::strcmp(a, "--scene") && has_value) {
      o.scene_path = argv[++i];
    } else if (!std::strcmp(a, "--lcm-url") && has_value) {
      o.lcm_url = argv[++i];
    } else if (!std::strcmp(a, "--rate") && has_value) {
      if (!parse_number(argv[++i], &v) || !(v >= 1 && v <= 100000))
        return bad("--rate must be a number in 1..100000, got", argv[i]);
      o.rate_hz = v;
    } else if (!std::strcmp(a, "--dump") && has_value) {
      o.dump_dir = argv[++i];
      if (o.dump_dir.empty()) return bad("--dump needs a directory, got", "an empty string");
    } else if (!std::strcmp(a, "--dump-every") && has_value) {
      if (!parse_number(argv[++i], &v) || !(v >= 1 && v <= 1e9) || v != double(int(v)))
        return bad("--dump-every must be a whole number >= 1, got", argv[i]);
      o.dump_every = int(v);
      o.dump_every_set = true;
    } else if (!std::strcmp(a, "--vtk") && has_value) {
      o.vtk_dir = argv[++i];
      if (o.vtk_dir.empty()) return bad("--vtk needs a directory, got", "an empty string");
    } else if (!std::strcmp(a, "--vtk-every") && has_value) {
      if (!parse_number(argv[++i], &v) || !(v >= 1 && v <= 1e9) || v != double(int(v)))
        return bad("--vtk-every must be a whole number >= 1, got", argv[i]);
      o.vtk_every = int(v);
    } else if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) {
      usage(stdout);
      *exit_now = true;
      return 0;
    } else {
      return bad("unknown or incomplete argument", a);
    }
  }
  if (o.scene_path.empty()) return bad("--scene FILE is required; got no", "--scene");
  if (!o.vtk_dir.empty() && !o.offline)
    return bad("--vtk writes frames of an offline run only; add --offline to", "--vtk");
  return 0;
}

}  // namespace sbs
