#include "realtime/lcm_link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace sbs::rt {

namespace {
constexpr int kProbeTimeoutMs = 200;
constexpr int kSocketTimeoutMs = 200;  // a stalled hub makes send/recv fail, not hang
}  // namespace

LcmLink::LcmLink(std::string url, lcm_t* shared, double retry_min_s, double retry_max_s)
    : url_(std::move(url)),
      retry_min_ns_(int64_t(retry_min_s * 1e9)),
      retry_max_ns_(int64_t(retry_max_s * 1e9)),
      backoff_ns_(retry_min_ns_) {
  if (shared) {
    lcm_ = shared;
    shared_ = true;
    fd_ = lcm_get_fileno(lcm_);
    ever_up_ = true;
    return;
  }
  if (url_.compare(0, 7, "tcpq://") == 0) {
    reconnectable_ = true;
    std::string rest = url_.substr(7);
    rest = rest.substr(0, rest.find('?'));
    const size_t colon = rest.rfind(':');
    host_ = rest.substr(0, colon);
    if (colon != std::string::npos) port_ = std::atoi(rest.c_str() + colon + 1);
    if (host_.empty()) host_ = "127.0.0.1";
  }
}

LcmLink::~LcmLink() {
  if (!shared_) drop();
}

void LcmLink::subscribe(const std::string& channel, Handler handler, void* user) {
  subs_.push_back({channel, handler, user});
  if (lcm_) handles_.push_back(lcm_subscribe(lcm_, channel.c_str(), handler, user));
  if (lcm_ && reconnectable_) fd_ = lcm_get_fileno(lcm_);
}

bool LcmLink::probe() const {
  addrinfo hints;
  std::memset(&hints, 0, sizeof hints);
  hints.ai_family = AF_INET;  // LCM's tcpq speaks IPv4 only
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(port_);
  if (getaddrinfo(host_.c_str(), port.c_str(), &hints, &res) != 0 || !res) return false;
  bool ok = false;
  const int s = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (s >= 0) {
    int r = connect(s, res->ai_addr, res->ai_addrlen);
    if (r != 0 && errno == EINPROGRESS) {
      pollfd p = {s, POLLOUT, 0};
      if (poll(&p, 1, kProbeTimeoutMs) == 1) {
        int err = 0;
        socklen_t len = sizeof err;
        getsockopt(s, SOL_SOCKET, SO_ERROR, &err, &len);
        r = err == 0 ? 0 : -1;
      }
    }
    ok = r == 0;
    close(s);
  }
  freeaddrinfo(res);
  return ok;
}

void LcmLink::tune_socket() const {
  if (fd_ < 0 || !reconnectable_) return;
  const int one = 1;
  setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // LCM does not set it
  timeval tv = {0, kSocketTimeoutMs * 1000};
  setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
}

void LcmLink::drop() {
  if (lcm_ && !shared_) {
    // LCM's tcpq provider frees its list of channels on destroy but not the names in it;
    // unsubscribing first frees them. Not when the hub is gone: tcpq would try to connect.
    if (fd_ >= 0 || !reconnectable_)
      for (lcm_subscription_t* h : handles_)
        if (h) lcm_unsubscribe(lcm_, h);
    lcm_destroy(lcm_);
  }
  handles_.clear();
  lcm_ = nullptr;
  fd_ = -1;
}

void LcmLink::retry_later(int64_t now_ns) {
  ++failed_attempts_;
  last_failed_ns_ = now_ns;
  next_attempt_ns_ = now_ns + backoff_ns_;
  backoff_ns_ = std::min(retry_max_ns_, backoff_ns_ * 2);
}

bool LcmLink::ensure(int64_t now_ns) {
  if (shared_) return true;
  if (lcm_ && (fd_ >= 0 || !reconnectable_)) return true;
  if (lcm_) drop();
  if (now_ns < next_attempt_ns_) return true;
  if (reconnectable_ && !probe()) {
    retry_later(now_ns);
    return true;
  }
  lcm_ = lcm_create(url_.c_str());
  if (!lcm_) {
    if (!reconnectable_) {
      error_ = "cannot open LCM URL '" + url_ + "' (unknown provider or bad address)";
      return false;
    }
    retry_later(now_ns);
    return true;
  }
  for (const Sub& s : subs_)
    handles_.push_back(lcm_subscribe(lcm_, s.channel.c_str(), s.handler, s.user));
  fd_ = lcm_get_fileno(lcm_);
  if (reconnectable_ && fd_ < 0) {  // the hub went away between the probe and the handshake
    drop();
    retry_later(now_ns);
    return true;
  }
  tune_socket();
  if (ever_up_) {
    ++reconnects_;
    if (last_failed_ns_ >= 0)
      reconnect_gap_ns_ = std::max(reconnect_gap_ns_, now_ns - last_failed_ns_);
  }
  ever_up_ = true;
  backoff_ns_ = retry_min_ns_;
  return true;
}

bool LcmLink::handle(int max_messages) {
  for (int i = 0; i < max_messages && lcm_ && fd_ >= 0; ++i) {
    pollfd p = {fd_, POLLIN, 0};
    if (i > 0 && poll(&p, 1, 0) != 1) break;
    if (lcm_handle(lcm_) != 0 && !reconnectable_) break;
    if (reconnectable_) fd_ = lcm_get_fileno(lcm_);
  }
  return up();
}

bool LcmLink::publish(const char* channel, const void* data, unsigned int size) {
  if (!up()) return false;
  const int r = lcm_publish(lcm_, channel, data, size);
  if (reconnectable_) fd_ = lcm_get_fileno(lcm_);
  return r == 0 && up();
}

}  // namespace sbs::rt
