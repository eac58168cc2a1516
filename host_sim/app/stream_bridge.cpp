// `hil run --tcp/--pty` stream bridge (stream_bridge.h). Host code: POSIX sockets, a pty,
// ppoll() for pacing and I/O in one call.
#include "stream_bridge.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <vector>

#include "hal_host/registers.h"
#include "proto/messages.h"
#include "proto/proto.h"
#include "stream_units.h"

namespace hinf::sim {
namespace {

namespace proto = hinf::proto;
using Clock = std::chrono::steady_clock;

void set_nonblocking(int fd) { fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK); }

struct Client {
  int fd = -1;
  int id = 0;  // for the arbiter (stream_units.h)
  bool is_pty = false;
  UnitSplitter in;
  std::deque<std::uint8_t> out;
};

constexpr std::size_t kMaxClients = 8;
constexpr std::size_t kMaxOutQueue = 1U << 20;  // a client that does not read loses its connection (TCP)
constexpr std::size_t kRingPeriods = 1U << 14;  // true angle history, 0.8 s at 20 kHz

class Bridge final : public StreamBridge {
 public:
  explicit Bridge(const BridgeOptions& o) : opt_(o) {
    if (o.tcp_port >= 0) open_tcp(o.tcp_port);
    if (o.pty) open_pty();
    wall0_ = Clock::now();
  }
  ~Bridge() override {
    flush_at_end();
    for (Client& c : clients_) close(c.fd);
    if (listen_fd_ >= 0) close(listen_fd_);
    if (pty_slave_fd_ >= 0) close(pty_slave_fd_);
  }

  void period(double t_s, std::uint64_t isr_calls, std::uint32_t theta_isr_q32, std::vector<std::uint8_t>& tx) override {
    theta_ring_[isr_calls % kRingPeriods] = theta_isr_q32;
    isr_calls_ = isr_calls;
    if (!tx.empty()) forward_output(tx);
    if (periods_++ == 0U) wall0_ = Clock::now();  // emulated t = 0 is now
    if (periods_ % 20U != 0U) return;              // service every 20 periods (1 ms at 20 kHz)
    service(t_s);
  }

 private:
  void open_tcp(int port) {
    listen_fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (listen_fd_ < 0) throw ConfigError(std::string("--tcp: socket: ") + std::strerror(errno));
    const int one = 1;
    setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(listen_fd_, 4) != 0)
      throw ConfigError("--tcp " + std::to_string(port) + ": cannot listen on 127.0.0.1:" + std::to_string(port) + ": " +
                        std::strerror(errno));
    socklen_t len = sizeof a;
    getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    set_nonblocking(listen_fd_);
    std::fprintf(stderr, "hil: stream on tcp:127.0.0.1:%u\n", ntohs(a.sin_port));
    std::fflush(stderr);
  }

  void open_pty() {
    const int m = posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0) throw ConfigError(std::string("--pty: ") + std::strerror(errno));
    const char* name = ptsname(m);
    if (!name) throw ConfigError("--pty: no slave name");
    const std::string path = name;
    // Keep the slave open ourselves: the master then never sees a hang-up between clients.
    pty_slave_fd_ = open(path.c_str(), O_RDWR | O_NOCTTY);
    if (pty_slave_fd_ >= 0) {
      termios t{};
      if (tcgetattr(pty_slave_fd_, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(pty_slave_fd_, TCSANOW, &t);
      }
    }
    set_nonblocking(m);
    Client c;
    c.fd = m;
    c.id = next_id_++;
    c.is_pty = true;
    clients_.push_back(std::move(c));
    std::fprintf(stderr, "hil: stream on pty:%s\n", path.c_str());
    std::fflush(stderr);
  }

  // Firmware output -> every client; telemetry frames get the true angle error.
  void forward_output(const std::vector<std::uint8_t>& tx) {
    std::vector<std::uint8_t> out;
    out.reserve(tx.size());
    for (std::uint8_t b : tx) {
      switch (dec_.feed(b, 0U)) {
        case proto::FrameDecoder::Event::text: out.push_back(b); break;
        case proto::FrameDecoder::Event::frame: {
          proto::Frame f = dec_.frame();
          if (f.type == static_cast<std::uint8_t>(proto::Msg::telemetry) && f.len == proto::kTelemetryLen) patch_angle(f);
          std::uint8_t w[proto::kMaxWireBytes];
          const std::size_t n = proto::encode_frame(f.type, f.seq, f.payload, f.len, w, sizeof w);
          out.insert(out.end(), w, w + n);
          break;
        }
        default: break;  // delimiters (re-created by encode_frame); the host link never corrupts a frame
      }
    }
    if (out.empty()) return;
    for (Client& c : clients_) {
      if (c.out.size() + out.size() > kMaxOutQueue) {
        if (c.is_pty) continue;  // nobody reads the pty: drop (bounded)
        close(c.fd);
        c.fd = -1;
        continue;
      }
      c.out.insert(c.out.end(), out.begin(), out.end());
    }
  }

  void patch_angle(proto::Frame& f) {
    const std::uint32_t period = proto::get_u32(f.payload);  // ISR calls at the latch
    const std::uint8_t state = f.payload[36];
    if (state != 3U /* run */ || isr_calls_ - period >= kRingPeriods || period > isr_calls_) return;
    const std::uint32_t theta_hat = proto::get_u32(f.payload + 28);
    const auto d = static_cast<std::int32_t>(theta_ring_[period % kRingPeriods] - theta_hat);
    const double urad = d * (2.0 * M_PI / 4294967296.0) * 1e6;
    proto::put_i32(f.payload + 38, static_cast<std::int32_t>(std::lround(urad)));
  }

  void service(double t_s) {
    // pacing: wait (servicing the sockets) until the wall clock reaches t_s / realtime
    for (;;) {
      double wait_s = 0;
      if (opt_.realtime > 0) {
        const double wall = std::chrono::duration<double>(Clock::now() - wall0_).count();
        wait_s = t_s / opt_.realtime - wall;
      }
      poll_once(wait_s > 0 ? wait_s : 0);
      if (wait_s <= 1e-4) break;
    }
  }

  void poll_once(double wait_s) {
    // fds[0] = the listener (if any), then one entry per client, in order (closed ones have none)
    std::vector<pollfd> fds;
    std::vector<std::size_t> client_of;  // fds index -> clients_ index
    if (listen_fd_ >= 0) fds.push_back({listen_fd_, POLLIN, 0});
    for (std::size_t i = 0; i < clients_.size(); ++i) {
      const Client& c = clients_[i];
      if (c.fd < 0) continue;
      fds.push_back({c.fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
      client_of.push_back(i);
    }
    timespec ts{static_cast<time_t>(wait_s), static_cast<long>((wait_s - std::floor(wait_s)) * 1e9)};
    if (ppoll(fds.data(), fds.size(), &ts, nullptr) <= 0) return;
    const std::size_t first = listen_fd_ >= 0 ? 1U : 0U;
    for (std::size_t j = 0; j < client_of.size(); ++j) {
      Client& c = clients_[client_of[j]];
      const short re = fds[first + j].revents;
      if (re & POLLIN) read_client(c);
      if (c.fd >= 0 && !c.out.empty() && (re & POLLOUT)) write_client(c);
      if (c.fd >= 0 && !c.is_pty && (re & (POLLHUP | POLLERR))) {
        close(c.fd);
        c.fd = -1;
      }
    }
    for (const Client& c : clients_)
      if (c.fd < 0) arbiter_.disconnected(c.id);  // control ends with the connection
    clients_.erase(std::remove_if(clients_.begin(), clients_.end(), [](const Client& c) { return c.fd < 0; }), clients_.end());
    // a new client last: it has no entry in this round's fds
    if (listen_fd_ >= 0 && (fds[0].revents & POLLIN)) accept_client();
  }

  void accept_client() {
    const int fd = accept(listen_fd_, nullptr, nullptr);
    if (fd < 0) return;
    if (clients_.size() >= kMaxClients) {
      close(fd);
      return;
    }
    set_nonblocking(fd);
    Client c;
    c.fd = fd;
    c.id = next_id_++;
    clients_.push_back(std::move(c));
  }

  void read_client(Client& c) {
    std::uint8_t buf[4096];
    const ssize_t n = read(c.fd, buf, sizeof buf);
    if (n == 0 && !c.is_pty) {
      close(c.fd);
      c.fd = -1;
      return;
    }
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EIO && !c.is_pty) {
        close(c.fd);
        c.fd = -1;
      }
      return;
    }
    auto& rx = hal::host::regs().rx;
    const auto now_us =
        static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - wall0_).count());
    c.in.feed(
        buf, static_cast<std::size_t>(n), now_us,
        [&](const StreamUnit& u) {
          if (arbiter_.admit(c.id, u)) {
            rx.insert(rx.end(), u.bytes.begin(), u.bytes.end());  // whole units only: clients never interleave
          } else {
            const std::vector<std::uint8_t> r = refusal(u);  // to its sender only
            c.out.insert(c.out.end(), r.begin(), r.end());
          }
        },
        [&c](const char* answer) { c.out.insert(c.out.end(), answer, answer + std::strlen(answer)); });
  }

  void write_client(Client& c) {
    std::uint8_t buf[8192];
    const std::size_t n = std::min(c.out.size(), sizeof buf);
    std::copy(c.out.begin(), c.out.begin() + static_cast<std::ptrdiff_t>(n), buf);
    const ssize_t w = c.is_pty ? write(c.fd, buf, n) : send(c.fd, buf, n, MSG_NOSIGNAL);
    if (w > 0) {
      c.out.erase(c.out.begin(), c.out.begin() + w);
    } else if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK && !c.is_pty) {
      close(c.fd);
      c.fd = -1;
    }
  }

  // End of the run: give the clients up to 0.2 s to take what is queued.
  void flush_at_end() {
    const auto t_end = Clock::now() + std::chrono::milliseconds(200);
    while (Clock::now() < t_end) {
      bool pending = false;
      for (const Client& c : clients_) pending = pending || (c.fd >= 0 && !c.is_pty && !c.out.empty());
      if (!pending) break;
      poll_once(0.01);
    }
  }

  BridgeOptions opt_;
  int listen_fd_ = -1;
  int pty_slave_fd_ = -1;
  std::vector<Client> clients_;
  Arbiter arbiter_;
  int next_id_ = 1;
  proto::FrameDecoder dec_;
  std::array<std::uint32_t, kRingPeriods> theta_ring_{};
  std::uint64_t isr_calls_ = 0;
  std::uint64_t periods_ = 0;
  Clock::time_point wall0_;
};

}  // namespace

std::unique_ptr<StreamBridge> make_stream_bridge(const BridgeOptions& o) { return std::make_unique<Bridge>(o); }

}  // namespace hinf::sim
