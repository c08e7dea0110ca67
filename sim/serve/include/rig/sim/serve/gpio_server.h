// The emulated rig's GPIO lines (e-stop, door interlock, "rig ready") on a
// TCP listener, protocol rig-gpio/1 (proto/gpio-tcp.md): `rigsim serve
// --gpio HOST:PORT`. rigd reads them with `gpio = "sim:HOST:PORT"`; tests
// drive them with `rigsim gpio HOST:PORT --estop on` or SIGUSR1/SIGUSR2 of
// rigsim serve. One thread: poll() over the listener and the clients.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "rig/proto/gpio_tcp.h"

namespace rig::sim::serve {

class GpioServer {
 public:
  /// `listen` is "HOST:PORT" (PORT 0 = any free port); `sim_now` gives the
  /// emulator's simulated time (s) stamped on every change.
  GpioServer(std::string listen, std::function<double()> sim_now);
  ~GpioServer();
  /// Binds and starts the thread. Throws DriverError naming the address.
  void start();
  void stop();
  /// Changes the lines named in `s` (thread-safe); clients hear it at once.
  /// `who` names the source in the log line.
  void set(const proto::gpio::Set& s, const std::string& who);
  proto::gpio::State state() const;
  /// Bound port (after start()).
  uint16_t port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The `gpio` subcommand of rigsim: drives (or prints) the lines of a
/// running `rigsim serve --gpio`.
struct GpioCommand {
  CLI::App* sub = nullptr;
  std::function<int()> run;
};
GpioCommand add_gpio_command(CLI::App& app);

}  // namespace rig::sim::serve
