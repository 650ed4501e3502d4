// SPDX-License-Identifier: GPL-3.0-or-later
// SimServer: a SimGrbl behind a pty master or a 127.0.0.1 TCP listener, on its own thread.
#include "fresa/machine/sim_server.hpp"

#include <algorithm>
#include <arpa/inet.h>
#include <cmath>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

namespace fresa::machine {

namespace {

using Clock = std::chrono::steady_clock;

void closeFd(int& fd)
{
    if (fd >= 0) ::close(fd);
    fd = -1;
}

void setNonBlocking(int fd)
{
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags >= 0) ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}

} // namespace

SimServer::SimServer(SimServerOptions options) : options_(std::move(options)), sim_(options_.controller)
{
    if (options_.tcpPort < 0 || options_.tcpPort > 65535)
        throw core::UsageError("simulator TCP port must be in 0..65535, got " + std::to_string(options_.tcpPort));
    if (options_.pumpIntervalMs < 1 || options_.pumpIntervalMs > 100)
        throw core::UsageError("simulator pump interval must be in 1..100 ms");
    if (!(options_.linkBytesPerSecond >= 0 && options_.linkBytesPerSecond <= 100e6))
        throw core::UsageError("simulator link rate must be 0 (unthrottled) or up to 100e6 bytes/s, got " +
                               std::to_string(options_.linkBytesPerSecond));
    creditTime_ = Clock::now();
    openLink();
    thread_ = std::thread([this] { pump(); });
}

SimServer::~SimServer() { stop(); }

void SimServer::openLink()
{
    if (options_.link == SimServerOptions::Link::Pty) {
        int m = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
        if (m < 0) throw TransportError(std::string("cannot create a pseudo-terminal: ") + std::strerror(errno));
        char name[128] = {};
        if (::grantpt(m) != 0 || ::unlockpt(m) != 0 || ::ptsname_r(m, name, sizeof name) != 0) {
            const int e = errno;
            ::close(m);
            throw TransportError(std::string("cannot set up the pseudo-terminal: ") + std::strerror(e));
        }
        // termios calls on a pty master act on the slave: raw mode there means the sender's
        // bytes are not echoed back and the controller's CR/LF arrive unchanged, even
        // before the sender configured its end.
        termios t{};
        if (::tcgetattr(m, &t) == 0) {
            ::cfmakeraw(&t);
            ::tcsetattr(m, TCSANOW, &t);
        }
        setNonBlocking(m);
        std::lock_guard lock(mutex_);
        master_ = m;
        ptyPath_ = name;
        return;
    }
    if (listener_ >= 0) return;
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) throw TransportError(std::string("cannot create a socket: ") + std::strerror(errno));
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(options_.tcpPort));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK); // loopback only: the simulator is not a network service
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 4) != 0) {
        const int e = errno;
        ::close(fd);
        throw TransportError("cannot listen on 127.0.0.1:" + std::to_string(options_.tcpPort) + ": " +
                             std::strerror(e));
    }
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    listener_ = fd;
}

std::string SimServer::describe() const
{
    if (options_.link == SimServerOptions::Link::Pty) return "pty " + ptyPath();
    return "tcp 127.0.0.1:" + std::to_string(tcpPort());
}

std::string SimServer::portSpec() const
{
    if (options_.link == SimServerOptions::Link::Pty) return ptyPath();
    return "tcp:127.0.0.1:" + std::to_string(tcpPort());
}

std::string SimServer::ptyPath() const
{
    std::lock_guard lock(mutex_);
    return ptyPath_;
}

int SimServer::tcpPort() const { return port_.load(); }

void SimServer::stop()
{
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    std::lock_guard lock(mutex_);
    closeFd(master_);
    closeFd(client_);
    closeFd(listener_);
    connected_ = false;
}

void SimServer::unplug()
{
    if (!thread_.joinable()) return;
    unplugRequest_ = true;
    const auto deadline = Clock::now() + std::chrono::seconds(1);
    while (unplugRequest_ && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void SimServer::replug()
{
    if (!thread_.joinable()) return;
    replugRequest_ = true;
    const auto deadline = Clock::now() + std::chrono::seconds(1);
    while (replugRequest_ && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

bool SimServer::unplugged() const { return unplugged_; }
bool SimServer::clientConnected() const { return connected_; }

std::vector<std::string> SimServer::receivedLines() const
{
    std::lock_guard lock(mutex_);
    return sim_.receivedLines();
}

std::size_t SimServer::overflowBytes() const
{
    std::lock_guard lock(mutex_);
    return sim_.overflowBytes();
}

void SimServer::inspect(const std::function<void(const SimGrbl&)>& f) const
{
    std::lock_guard lock(mutex_);
    f(sim_);
}

void SimServer::injectAlarm(int code)
{
    std::lock_guard lock(mutex_);
    sim_.injectAlarm(code);
}

// --- the pump thread (the only thread that touches the descriptors after construction) ---

void SimServer::closeLink()
{
    // Caller holds mutex_. Flag first: a sender seeing the hang-up finds unplugged() true.
    unplugged_ = true;
    if (options_.link == SimServerOptions::Link::Pty) closeFd(master_);
    else closeFd(client_);
    toClient_.clear();
    connected_ = false;
}

void SimServer::attach()
{
    // Caller holds mutex_. Like an Arduino reset by DTR when the port opens: the sender
    // sees a fresh banner and empty buffers.
    toClient_.clear();
    drainController(false);
    if (!sim_.connected()) sim_.reconnect();
    else if (options_.resetOnConnect) sim_.write("\x18");
}

void SimServer::drainController(bool deliver)
{
    // Caller holds mutex_.
    char buf[4096];
    try {
        for (;;) {
            const std::size_t n = sim_.read(buf, sizeof buf, std::chrono::milliseconds(0));
            if (n == 0) break;
            if (deliver) toClient_.append(buf, n);
        }
    } catch (const TransportError&) {
        closeLink(); // the disconnect fault fired: pull the cable
    }
}

void SimServer::refillCredit()
{
    // Token bucket per direction: rate x elapsed wall time, capped at a UART-sized burst.
    const double rate = options_.linkBytesPerSecond;
    if (rate <= 0) return;
    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - creditTime_).count();
    creditTime_ = now;
    const double burst = std::max(16.0, rate * 0.002);
    rxCredit_ = std::min(rxCredit_ + rate * dt, burst);
    txCredit_ = std::min(txCredit_ + rate * dt, burst);
}

bool SimServer::mayRead() const { return options_.linkBytesPerSecond <= 0 || rxCredit_ >= 1.0; }
bool SimServer::mayWrite() const { return options_.linkBytesPerSecond <= 0 || txCredit_ >= 1.0; }

int SimServer::throttledPollMs(bool wantRead, bool wantWrite) const
{
    // While a direction waits for credit, wake up when one byte's worth has accumulated
    // (>= 1 ms: poll's resolution) instead of sleeping a whole pump interval.
    const double rate = options_.linkBytesPerSecond;
    if (rate <= 0) return options_.pumpIntervalMs;
    double need = 0;
    if (wantRead && !mayRead()) need = std::max(need, 1.0 - rxCredit_);
    if (wantWrite && !mayWrite()) need = std::max(need, 1.0 - txCredit_);
    if (need <= 0) return options_.pumpIntervalMs;
    const int ms = static_cast<int>(std::ceil(need / rate * 1000.0));
    return std::clamp(ms, 1, options_.pumpIntervalMs);
}

void SimServer::flushToClient()
{
    // Caller holds mutex_.
    const int fd = options_.link == SimServerOptions::Link::Pty ? master_ : client_;
    const bool throttled = options_.linkBytesPerSecond > 0;
    while (fd >= 0 && !toClient_.empty()) {
        std::size_t n = toClient_.size();
        if (throttled) {
            n = std::min(n, static_cast<std::size_t>(txCredit_));
            if (n == 0) return; // the rest goes out when the link has time for it
        }
        const ssize_t r = options_.link == SimServerOptions::Link::Pty
                              ? ::write(fd, toClient_.data(), n)
                              : ::send(fd, toClient_.data(), n, MSG_NOSIGNAL);
        if (r > 0) {
            toClient_.erase(0, static_cast<std::size_t>(r));
            if (throttled) txCredit_ -= static_cast<double>(r);
            continue;
        }
        if (r < 0 && errno == EINTR) continue;
        if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
        // The sender went away.
        toClient_.clear();
        if (options_.link == SimServerOptions::Link::Tcp) closeFd(client_);
        connected_ = false;
        return;
    }
}

void SimServer::pumpPty()
{
    int fd;
    {
        std::lock_guard lock(mutex_);
        fd = master_;
    }
    if (fd < 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(options_.pumpIntervalMs));
        return;
    }
    refillCredit();
    bool pending;
    {
        std::lock_guard lock(mutex_);
        pending = !toClient_.empty();
    }
    // Ask for input only while the link has credit for it (else poll would report the
    // waiting bytes at once and the pump would spin).
    pollfd p{fd, static_cast<short>((mayRead() ? POLLIN : 0) | (pending && mayWrite() ? POLLOUT : 0)), 0};
    ::poll(&p, 1, throttledPollMs(true, pending));
    refillCredit();
    if (p.revents & POLLHUP) {
        // No process has the slave open (POLLHUP stays set until one does: sleep, do not spin).
        {
            std::lock_guard lock(mutex_);
            connected_ = false;
            toClient_.clear();
            drainController(false);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(options_.pumpIntervalMs));
        return;
    }
    std::lock_guard lock(mutex_);
    if (!connected_) {
        connected_ = true;
        attach();
    }
    if ((p.revents & POLLIN) && mayRead()) {
        char buf[4096];
        std::size_t n = sizeof buf;
        if (options_.linkBytesPerSecond > 0) n = std::min(n, static_cast<std::size_t>(rxCredit_));
        const ssize_t r = ::read(fd, buf, n);
        if (r > 0) {
            if (options_.linkBytesPerSecond > 0) rxCredit_ -= static_cast<double>(r);
            try {
                sim_.write(std::string_view(buf, static_cast<std::size_t>(r)));
            } catch (const TransportError&) {
                closeLink();
                return;
            }
        }
    }
    drainController(true);
    flushToClient();
}

void SimServer::pumpTcp()
{
    int client, listener;
    bool pending;
    {
        std::lock_guard lock(mutex_);
        client = client_;
        listener = listener_;
        pending = !toClient_.empty();
    }
    refillCredit();
    pollfd p[2] = {{listener, POLLIN, 0},
                   {client, static_cast<short>((mayRead() ? POLLIN : 0) | (pending && mayWrite() ? POLLOUT : 0)), 0}};
    if (unplugged_) p[0].fd = -1; // not accepting until replug()
    ::poll(p, 2, throttledPollMs(client >= 0, pending));
    refillCredit();
    std::lock_guard lock(mutex_);
    if (p[0].revents & POLLIN) {
        const int fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd >= 0) {
            if (client_ >= 0) {
                static const char busy[] = "[MSG:busy: another sender is connected]\r\n";
                (void)!::send(fd, busy, sizeof busy - 1, MSG_NOSIGNAL);
                ::close(fd);
            } else {
                int one = 1;
                ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                client_ = fd;
                connected_ = true;
                attach();
            }
        }
    }
    if (client_ >= 0 && client_ == client && (p[1].revents & (POLLIN | POLLHUP | POLLERR)) && mayRead()) {
        char buf[4096];
        std::size_t n = sizeof buf;
        if (options_.linkBytesPerSecond > 0) n = std::min(n, static_cast<std::size_t>(rxCredit_));
        const ssize_t r = ::recv(client_, buf, n, 0);
        if (r > 0) {
            if (options_.linkBytesPerSecond > 0) rxCredit_ -= static_cast<double>(r);
            try {
                sim_.write(std::string_view(buf, static_cast<std::size_t>(r)));
            } catch (const TransportError&) {
                closeLink();
                return;
            }
        } else if (r == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
            closeFd(client_); // the sender left; wait for the next one
            connected_ = false;
            toClient_.clear();
        }
    }
    drainController(client_ >= 0);
    flushToClient();
}

void SimServer::pump()
{
    auto last = Clock::now();
    while (!stop_) {
        if (unplugRequest_) {
            std::lock_guard lock(mutex_);
            closeLink();
            unplugRequest_ = false;
        }
        if (replugRequest_) {
            try {
                if (options_.link == SimServerOptions::Link::Pty) {
                    bool needNew;
                    {
                        std::lock_guard lock(mutex_);
                        needNew = master_ < 0;
                    }
                    if (needNew) openLink();
                }
            } catch (const TransportError&) {
                // No pty available: stay unplugged.
            }
            std::lock_guard lock(mutex_);
            sim_.reconnect(); // as after a power cycle: empty buffers, banner, faults spent
            unplugged_ = options_.link == SimServerOptions::Link::Pty && master_ < 0;
            replugRequest_ = false;
        }
        if (options_.link == SimServerOptions::Link::Pty) pumpPty();
        else pumpTcp();
        // The controller runs in real time: motion advances by the wall clock.
        const auto now = Clock::now();
        std::lock_guard lock(mutex_);
        sim_.advance(now - last);
        last = now;
    }
}

} // namespace fresa::machine
