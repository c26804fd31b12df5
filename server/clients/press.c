/* softbreak-press: a scripted haptic device for softbreak-server, in plain C99 over LCM.
 *
 * It plays what a device bridge does: at a fixed rate it sends the pose of tool 0 (a sphere
 * pressed straight down into the block) and reads back the force the server answers with,
 * matched to the pose by its sequence number, so it can print the pose-to-force round trip.
 * It stops once the block has broken (the force fell well below its peak after splits began),
 * or after --duration seconds when given. Copy it as the start of a real device bridge: replace
 * pose_at() by the device's reading and print_force() by writing the force to the device.
 *
 *   softbreak-hub &
 *   softbreak-server --scene paper-sphere.json --lcm-url tcpq://127.0.0.1:7700 &
 *   softbreak-press --url tcpq://127.0.0.1:7700
 *
 * The last line of stdout is a JSON summary (forces, latencies, splits). Exit status: 0 when the
 * block broke (or --duration ran out), 1 when it did not break within --timeout, 2 on bad
 * arguments. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/select.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <poll.h>

#include <lcm/lcm.h>

#include "lcmtypes/softbreak_fracture_event_t.h"
#include "lcmtypes/softbreak_tool_force_t.h"
#include "lcmtypes/softbreak_tool_pose_t.h"

#define MAX_SAMPLES (1 << 20) /* round trips kept for percentiles (about 17 min at 1 kHz) */
#define SEND_RING 4096        /* send times by seq, for matching answers */

typedef struct {
  const char* url;
  double rate;     /* poses per second */
  double start[3]; /* first pose: above the block, just out of contact */
  double speed;    /* m/s downwards */
  double depth;    /* the sphere goes down at most this far, then holds */
  double duration; /* > 0: stream this long, pressing and lifting in cycles */
  double timeout;  /* press mode: give up after this long */
  double give_way; /* broken when the force falls below this fraction of its peak */
  const char* csv; /* per-pose round trips */
  int quiet;
} Args;

typedef struct {
  int64_t sent_us[SEND_RING];
  int64_t sent_seq[SEND_RING];
  double* rtt_us;
  long n_rtt;
  long forces, answered;
  int64_t last_answered_seq;
  double force[3], magnitude, peak, after_peak_min;
  int contacts, state;
  int64_t force_us;    /* when the last force arrived (0: none yet) */
  int stale;           /* no force for FORCE_TIMEOUT_US: rendering zero */
  long force_timeouts; /* times the force went stale and was zeroed */
  long splits;
  int broke;
  FILE* csv;
  softbreak_tool_force_t_subscription_t* force_sub;
  softbreak_fracture_event_t_subscription_t* fracture_sub;
  int32_t source; /* this client's id in its poses, echoed in the forces */
} State;

/* Twice the server's default watchdog (50 ms): a bridge zeroes the force after this long without
 * one from the server. */
#define FORCE_TIMEOUT_US 100000
/* Between attempts while the hub is away: forces return within about 10 ms of its return. */
#define RECONNECT_US 10000

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static int64_t now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* The scripted device: down at constant speed, held at the bottom; with --duration, up and
 * down again in cycles. */
static void pose_at(const Args* a, double t, double pos[3]) {
  double travel = a->speed * t;
  if (a->duration > 0) {
    const double cycle = 2 * a->depth / a->speed + 1.0; /* down, 0.5 s hold, up, 0.5 s hold */
    double u = fmod(t, cycle) * a->speed;
    if (u <= a->depth)
      travel = u;
    else if (u <= a->depth + 0.5 * a->speed)
      travel = a->depth;
    else if (u <= 2 * a->depth + 0.5 * a->speed)
      travel = 2 * a->depth + 0.5 * a->speed - u;
    else
      travel = 0;
  }
  if (travel > a->depth) travel = a->depth;
  pos[0] = a->start[0];
  pos[1] = a->start[1];
  pos[2] = a->start[2] - travel;
}

static void on_force(const lcm_recv_buf_t* rbuf, const char* channel,
                     const softbreak_tool_force_t* m, void* user) {
  State* s = (State*)user;
  const int64_t now = now_us();
  (void)rbuf;
  (void)channel;
  if (m->tool != 0) return;
  ++s->forces;
  s->force_us = now;
  s->stale = 0;
  memcpy(s->force, m->force, sizeof s->force);
  s->magnitude =
      sqrt(m->force[0] * m->force[0] + m->force[1] * m->force[1] + m->force[2] * m->force[2]);
  s->contacts = m->contacts;
  s->state = m->state;
  if (s->magnitude > s->peak) {
    s->peak = s->magnitude;
    s->after_peak_min = s->magnitude;
  } else if (s->magnitude < s->after_peak_min) {
    s->after_peak_min = s->magnitude;
  }
  /* The first force that answers a pose of ours gives its round trip; later ones repeat it. */
  if (m->pose_source == s->source && m->pose_seq >= 0 && m->pose_seq != s->last_answered_seq) {
    const int slot = (int)(m->pose_seq % SEND_RING);
    s->last_answered_seq = m->pose_seq;
    if (s->sent_seq[slot] == m->pose_seq) {
      const double rtt = (double)(now - s->sent_us[slot]);
      ++s->answered;
      if (s->n_rtt < MAX_SAMPLES) s->rtt_us[s->n_rtt++] = rtt;
      if (s->csv)
        fprintf(s->csv, "%lld,%lld,%.1f,%.6f,%d\n", (long long)m->pose_seq, (long long)m->tick, rtt,
                s->magnitude, m->contacts);
    }
  }
}

static void on_fracture(const lcm_recv_buf_t* rbuf, const char* channel,
                        const softbreak_fracture_event_t* m, void* user) {
  State* s = (State*)user;
  (void)rbuf;
  (void)channel;
  s->splits += m->splits;
}

/* (Re)connects: with tcpq a hub that is down leaves lcm_get_fileno() at -1, and then
 * lcm_handle_timeout() would abort, so the fd is checked and the lcm_t made again. */
/* tcpq: does the hub accept a TCP connection now? (LCM prints on every failed attempt.) */
static int hub_listening(const char* url) {
  const char* colon;
  struct sockaddr_in sa;
  int fd, ok;
  char host[64] = "127.0.0.1";
  if (strncmp(url, "tcpq://", 7) != 0) return 1;
  colon = strrchr(url + 7, ':');
  memset(&sa, 0, sizeof sa);
  sa.sin_family = AF_INET;
  sa.sin_port = htons((uint16_t)(colon ? atoi(colon + 1) : 7700));
  if (colon && colon > url + 7 && (size_t)(colon - url - 7) < sizeof host) {
    memcpy(host, url + 7, (size_t)(colon - url - 7));
    host[colon - url - 7] = 0;
  }
  if (inet_pton(AF_INET, host, &sa.sin_addr) != 1) return 1; /* a name: let LCM resolve it */
  fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
  if (fd < 0) return 0;
  ok = connect(fd, (struct sockaddr*)&sa, sizeof sa) == 0;
  if (!ok && errno == EINPROGRESS) {
    struct pollfd p;
    int err = 0;
    socklen_t len = sizeof err;
    p.fd = fd;
    p.events = POLLOUT;
    ok = poll(&p, 1, 50) == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && !err;
  }
  close(fd);
  return ok;
}

static lcm_t* connect_lcm(const char* url, State* s) {
  lcm_t* lc;
  int fd;
  const int one = 1;
  if (!hub_listening(url)) return NULL;
  lc = lcm_create(url);
  if (!lc) return NULL;
  s->force_sub = softbreak_tool_force_t_subscribe(lc, "SOFTBREAK_TOOL_FORCE", on_force, s);
  s->fracture_sub = softbreak_fracture_event_t_subscribe(lc, "SOFTBREAK_FRACTURE", on_fracture, s);
  fd = lcm_get_fileno(lc);
  if (fd < 0 && strncmp(url, "tcpq://", 7) == 0) {
    lcm_destroy(lc);
    return NULL;
  }
  if (strncmp(url, "tcpq://", 7) == 0) /* LCM does not set it: Nagle adds tens of ms */
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return lc;
}

/* Unsubscribing first frees the channel names LCM's tcpq keeps (lcm_destroy does not); with
 * the hub gone it would try to connect, so then the few bytes are left. */
static void disconnect_lcm(lcm_t* lc, State* s) {
  if (lcm_get_fileno(lc) >= 0) {
    softbreak_tool_force_t_unsubscribe(lc, s->force_sub);
    softbreak_fracture_event_t_unsubscribe(lc, s->fracture_sub);
  }
  lcm_destroy(lc);
}

static int cmp_double(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : x > y;
}

static double quantile(const double* sorted, long n, double p) {
  long i;
  if (n == 0) return 0;
  i = (long)ceil(p * (double)n) - 1;
  if (i < 0) i = 0;
  if (i >= n) i = n - 1;
  return sorted[i];
}

static int parse_args(int argc, char** argv, Args* a) {
  int i;
  a->url = "tcpq://127.0.0.1:7700";
  a->rate = 1000;
  a->start[0] = 0.05, a->start[1] = 0.05, a->start[2] = 0.071;
  a->speed = 0.05;
  a->depth = 0.031; /* holds with the sphere's centre 1 cm into the block */
  a->duration = 0;
  a->timeout = 10;
  a->give_way = 0.8;
  a->csv = NULL;
  a->quiet = 0;
  for (i = 1; i < argc; ++i) {
    const char* o = argv[i];
    const int v = i + 1 < argc;
    if (!strcmp(o, "--url") && v)
      a->url = argv[++i];
    else if (!strcmp(o, "--rate") && v)
      a->rate = atof(argv[++i]);
    else if (!strcmp(o, "--speed") && v)
      a->speed = atof(argv[++i]);
    else if (!strcmp(o, "--depth") && v)
      a->depth = atof(argv[++i]);
    else if (!strcmp(o, "--duration") && v)
      a->duration = atof(argv[++i]);
    else if (!strcmp(o, "--timeout") && v)
      a->timeout = atof(argv[++i]);
    else if (!strcmp(o, "--give-way") && v)
      a->give_way = atof(argv[++i]);
    else if (!strcmp(o, "--csv") && v)
      a->csv = argv[++i];
    else if (!strcmp(o, "--quiet"))
      a->quiet = 1;
    else if (!strcmp(o, "--start") && i + 3 < argc) {
      a->start[0] = atof(argv[++i]);
      a->start[1] = atof(argv[++i]);
      a->start[2] = atof(argv[++i]);
    } else {
      fprintf(
          stderr,
          "softbreak-press: unknown or incomplete argument '%s'\n"
          "usage: softbreak-press [--url URL] [--rate HZ] [--start X Y Z] [--speed M/S]\n"
          "         [--depth M] [--duration S] [--timeout S] [--give-way F] [--csv FILE] "
          "[--quiet]\n"
          "  defaults: tcpq://127.0.0.1:7700, 1000 Hz, start 0.05 0.05 0.071, 0.05 m/s, 0.031 m,\n"
          "  press until the block breaks (force below 0.8 x its peak after splits), timeout 10 "
          "s\n",
          o);
      return 0;
    }
  }
  if (!(a->rate >= 1 && a->rate <= 100000) || !(a->speed > 0) || !(a->depth > 0) ||
      !(a->timeout > 0) || !(a->duration >= 0) || !(a->give_way > 0 && a->give_way < 1)) {
    fprintf(stderr,
            "softbreak-press: --rate must be in 1..100000 and --speed, --depth, --timeout > 0,"
            " --give-way in (0, 1); got rate %g speed %g depth %g timeout %g give-way %g\n",
            a->rate, a->speed, a->depth, a->timeout, a->give_way);
    return 0;
  }
  return 1;
}

int main(int argc, char** argv) {
  Args a;
  State* s;
  lcm_t* lc = NULL;
  int64_t t0, next_ns, last_print = 0, next_connect = 0, period;
  long seq = 0, sent = 0, i;
  int status;
  struct timespec ts;
  struct sigaction sa;
  if (!parse_args(argc, argv, &a)) return 2;
  s = (State*)calloc(1, sizeof *s);
  if (!s || !(s->rtt_us = (double*)malloc(MAX_SAMPLES * sizeof(double)))) {
    fprintf(stderr, "softbreak-press: out of memory\n");
    return 2;
  }
  for (i = 0; i < SEND_RING; ++i) s->sent_seq[i] = -1;
  s->last_answered_seq = -1;
  s->source = (int32_t)(getpid() & 0x7FFFFFFF); /* distinct from other bridges on the hub */
  if (a.csv) {
    s->csv = fopen(a.csv, "w");
    if (!s->csv) {
      fprintf(stderr, "softbreak-press: cannot write --csv %s: %s\n", a.csv, strerror(errno));
      return 2;
    }
    fprintf(s->csv, "seq,tick,rtt_us,force_n,contacts\n");
  }
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  period = (int64_t)(1e9 / a.rate);
  lc = connect_lcm(a.url, s); /* before the clock starts: connecting takes milliseconds */
  clock_gettime(CLOCK_MONOTONIC, &ts);
  next_ns = (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
  t0 = now_us();
  while (!g_stop) {
    softbreak_tool_pose_t p;
    const double t = (double)(now_us() - t0) * 1e-6;
    struct timeval tv;
    fd_set fds;
    int fd;
    if (a.duration > 0 ? t >= a.duration : (s->broke || t >= a.timeout)) break;
    if (!lc && now_us() >= next_connect) {
      lc = connect_lcm(a.url, s);
      if (!lc) next_connect = now_us() + RECONNECT_US;
    }
    /* One pose per period, on absolute deadlines. */
    memset(&p, 0, sizeof p);
    p.utime = now_us();
    p.seq = seq++;
    p.source = s->source;
    p.tool = 0;
    pose_at(&a, t, p.position);
    p.orientation[0] = 1;
    if (lc) {
      s->sent_us[p.seq % SEND_RING] = p.utime;
      s->sent_seq[p.seq % SEND_RING] = p.seq;
      if (softbreak_tool_pose_t_publish(lc, "SOFTBREAK_TOOL_POSE", &p) == 0) ++sent;
    }
    /* Read what arrived until the next deadline. Late by more than a period: skip ahead, since
     * a burst of catch-up poses would move the tool in one tick as far as it went meanwhile. */
    next_ns += period;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    if (next_ns < (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec - period)
      next_ns = (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
    for (;;) {
      int64_t left_ns;
      clock_gettime(CLOCK_MONOTONIC, &ts);
      left_ns = next_ns - ((int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec);
      if (left_ns <= 0 || g_stop) break;
      if (!lc || lcm_get_fileno(lc) < 0) {
        if (lc) {
          disconnect_lcm(lc, s);
          lc = NULL;
          next_connect = now_us() + RECONNECT_US;
          fprintf(stderr, "softbreak-press: connection lost; reconnecting\n");
        }
        ts.tv_sec = (time_t)(next_ns / 1000000000);
        ts.tv_nsec = (long)(next_ns % 1000000000);
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        break;
      }
      /* select() takes microseconds; poll()'s milliseconds would overshoot the deadline. */
      fd = lcm_get_fileno(lc);
      FD_ZERO(&fds);
      FD_SET(fd, &fds);
      tv.tv_sec = (time_t)(left_ns / 1000000000);
      tv.tv_usec = (suseconds_t)((left_ns % 1000000000) / 1000);
      if (select(fd + 1, &fds, NULL, NULL, &tv) > 0) lcm_handle(lc);
    }
    /* A device bridge renders s->force here. If the server has gone quiet (crashed, the hub
     * down, the network gone), the last force must not stay on the motor: after
     * FORCE_TIMEOUT_US without one, render zero until forces come again. */
    if (s->force_us > 0 && !s->stale && now_us() - s->force_us > FORCE_TIMEOUT_US) {
      s->stale = 1;
      ++s->force_timeouts;
      s->force[0] = s->force[1] = s->force[2] = s->magnitude = 0;
      fprintf(stderr, "softbreak-press: no force for %d ms: rendering zero\n",
              FORCE_TIMEOUT_US / 1000);
    }
    if (s->splits > 0 && s->peak > 0 && s->after_peak_min < a.give_way * s->peak) s->broke = 1;
    if (!a.quiet && now_us() - last_print > 100000) {
      last_print = now_us();
      printf("t %.2f s  z %.4f m  force %.3f N  contacts %d  splits %ld  rtt %.0f us%s\n", t,
             p.position[2], s->magnitude, s->contacts, s->splits,
             s->n_rtt ? s->rtt_us[s->n_rtt - 1] : 0.0, s->state == 1 ? "  (watchdog)" : "");
      fflush(stdout);
    }
  }
  if (lc) disconnect_lcm(lc, s);
  if (s->csv) fclose(s->csv);
  qsort(s->rtt_us, (size_t)s->n_rtt, sizeof(double), cmp_double);
  printf(
      "{\"client\":\"softbreak-press\",\"url\":\"%s\",\"poses_sent\":%ld,\"forces_received\":%ld,"
      "\"answered\":%ld,\"rtt_us\":{\"p50\":%.1f,\"p99\":%.1f,\"max\":%.1f},"
      "\"peak_force\":%.6f,\"min_force_after_peak\":%.6f,\"last_force\":%.6f,\"splits\":%ld,"
      "\"broke\":%s,\"force_timeouts\":%ld}\n",
      a.url, sent, s->forces, s->answered, quantile(s->rtt_us, s->n_rtt, 0.5),
      quantile(s->rtt_us, s->n_rtt, 0.99), s->n_rtt ? s->rtt_us[s->n_rtt - 1] : 0.0, s->peak,
      s->after_peak_min, s->magnitude, s->splits, s->broke ? "true" : "false", s->force_timeouts);
  status = a.duration > 0 || s->broke ? 0 : 1;
  free(s->rtt_us);
  free(s);
  return status;
}
