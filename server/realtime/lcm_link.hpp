// An LCM connection that outlives its transport. With tcpq, a hub that is down or dies leaves
// lcm_create succeeding and lcm_get_fileno returning -1, and lcm_handle_timeout would then abort
// on FD_SET(-1). So the link never calls lcm_handle_timeout: its owner polls fd() itself, and
// when the socket is gone the lcm_t is destroyed and made again (subscriptions re-applied) with
// exponential backoff, after a quick TCP probe so that LCM does not print on every attempt.
// One thread owns a link; the lcm_t may still be shared with other publishers (memq).
#pragma once
#include <lcm/lcm.h>

#include <cstdint>
#include <string>
#include <vector>

namespace sbs::rt {

class LcmLink {
 public:
  using Handler = void (*)(const lcm_recv_buf_t* rbuf, const char* channel, void* user);

  // url: any LCM URL. shared: an lcm_t the caller owns (memq within one process), used as it is
  // and never re-created; NULL to create one from url. Retry delays in seconds.
  LcmLink(std::string url, lcm_t* shared, double retry_min_s = 0.02, double retry_max_s = 1.0);
  ~LcmLink();
  LcmLink(const LcmLink&) = delete;
  LcmLink& operator=(const LcmLink&) = delete;

  // Subscribes now if up, and again after every reconnection.
  void subscribe(const std::string& channel, Handler handler, void* user);

  // Connects when down and the backoff allows. Returns false only when the URL can never work
  // (unknown provider, bad address), with the reason in error().
  bool ensure(int64_t now_ns);
  bool up() const { return lcm_ != nullptr && (fd_ >= 0 || !reconnectable_); }
  int fd() const { return fd_; }  // -1 when down (or a provider without one)
  int64_t next_attempt_ns() const { return next_attempt_ns_; }
  // After poll() found fd() readable: dispatches up to max_messages that are waiting.
  // Returns false if the link went down meanwhile.
  bool handle(int max_messages);
  // Publishes one message; false (dropped) when down or when sending failed.
  bool publish(const char* channel, const void* data, unsigned int size);

  int64_t reconnects() const { return reconnects_; }  // re-creations after a loss
  // The longest time from the last failed attempt to the reconnection that followed: an upper
  // bound of how long after the hub's return the link came up again (the hub was still down
  // at that attempt).
  int64_t reconnect_gap_ns() const { return reconnect_gap_ns_; }
  int64_t failed_attempts() const { return failed_attempts_; }
  const std::string& error() const { return error_; }
  const std::string& url() const { return url_; }
  lcm_t* lcm() { return lcm_; }

 private:
  struct Sub {
    std::string channel;
    Handler handler;
    void* user;
  };
  bool probe() const;  // tcpq: does the hub accept a TCP connection right now?
  void drop();         // destroy the lcm_t (the next attempt is scheduled by the caller)
  void tune_socket() const;
  void retry_later(int64_t now_ns);  // counts a failed attempt, doubles the backoff

  std::string url_;
  lcm_t* lcm_ = nullptr;
  bool shared_ = false;
  bool reconnectable_ = false;  // tcpq: the connection can be lost and made again
  std::string host_;
  int port_ = 7700;
  int fd_ = -1;
  std::vector<Sub> subs_;
  std::vector<lcm_subscription_t*> handles_;  // of the current lcm_t
  int64_t retry_min_ns_, retry_max_ns_, backoff_ns_;
  int64_t next_attempt_ns_ = 0;
  bool ever_up_ = false;
  int64_t reconnects_ = 0, failed_attempts_ = 0;
  int64_t last_failed_ns_ = -1, reconnect_gap_ns_ = 0;
  std::string error_;
};

}  // namespace sbs::rt
