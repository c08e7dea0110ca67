#include "rig/drivers/turntable_worker.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace rig::drivers {

std::string_view axis_name(Axis a) {
  switch (a) {
    case Axis::outer:
      return "outer";
    case Axis::middle:
      return "middle";
    case Axis::inner:
      return "inner";
  }
  return "?";
}

std::string_view fault_cause_name(FaultCause c) {
  switch (c) {
    case FaultCause::none:
      return "none";
    case FaultCause::estop:
      return "estop";
    case FaultCause::interlock:
      return "interlock";
    case FaultCause::limit:
      return "limit";
    case FaultCause::following_error:
      return "following_error";
    case FaultCause::drive_fault:
      return "drive_fault";
    case FaultCause::link_lost:
      return "link_lost";
    case FaultCause::watchdog:
      return "watchdog";
    case FaultCause::other:
      return "other";
  }
  return "?";
}

bool fault_clearable_by_preflight(FaultCause c) {
  return c == FaultCause::watchdog || c == FaultCause::link_lost;
}

std::string AxisState::fault_text() const {
  return fault_detail.empty() ? std::string(fault_cause_name(fault_cause)) : fault_detail;
}

std::string TurntableCommand::name() const {
  const std::string ax(axis_name(axis));
  switch (kind) {
    case Kind::position:
      return "move " + ax;
    case Kind::rate:
      return "rate " + ax;
    case Kind::off:
      return "off " + ax;
    case Kind::limits:
      return "set limits " + ax;
    case Kind::stop_all:
      return "stop all";
    case Kind::clear_faults:
      return "clear faults";
  }
  return "?";
}

namespace {
using Clock = std::chrono::steady_clock;
struct Queued {
  TurntableCommand cmd;
  Completion done;
  uint64_t stop_gen = 0;  ///< stops raised before it was submitted
};
}  // namespace

struct TurntableWorker::Impl final : TurntableLink {
  TurntableProtocol& p;
  WorkerOptions opt;
  std::string what;

  mutable std::mutex m;
  std::condition_variable cv;       ///< wakes the worker (queue, stop, poll period, shutdown)
  std::condition_variable stop_cv;  ///< wakes the stop lane
  std::deque<Queued> queue;
  std::vector<Completion> stop_waiters;
  bool stop_requested = false;
  bool stop_owed = false;  ///< a stop failed while not connected: send it after reconnecting
  bool stopping = false, started = false;
  TurntableState st;
  std::string ident;
  std::function<void(const TurntableState&)> state_cb;
  std::atomic<uint64_t> stop_gen{0};  ///< stops raised so far
  std::atomic<int64_t> poll_us{0};

  // The link: send_stop() runs only while `linked`, never during open/close.
  std::mutex link_m;
  bool linked = false;

  // Worker thread only.
  uint64_t exec_gen = 0;   ///< stop_gen when the running command started
  bool executing = false;  ///< in execute(): only commands give way to a stop
  std::thread worker, stopper;

  Impl(TurntableProtocol& proto, WorkerOptions o) : p(proto), opt(o), what(proto.describe()) {
    poll_us = std::max<int64_t>(0, opt.poll_period.count());
  }

  // ---- TurntableLink ------------------------------------------------------------
  bool stop_raised() const override {
    return executing && stop_gen.load(std::memory_order_acquire) != exec_gen;
  }
  bool work_waiting() const override {
    std::lock_guard lk(m);
    return stopping || !queue.empty();
  }
  void publish(const TurntableState& r, bool complete) override {
    std::function<void(const TurntableState&)> cb;
    TurntableState s;
    {
      std::lock_guard lk(m);
      // Not `connected`: that is the worker's, set once open() and the
      // first poll are done (a reading during open() may be partial).
      st.axis = r.axis;
      st.estop = r.estop;
      st.interlock_closed = r.interlock_closed;
      st.watchdog_lapsed = r.watchdog_lapsed;
      st.table_time_s = r.table_time_s;
      st.polled_at = Clock::now();
      if (!complete) return;
      ++st.polls;
      if (!state_cb) return;
      cb = state_cb;
      s = st;
    }
    cb(s);
  }
  void note(const std::string& event) override {
    std::lock_guard lk(m);
    st.last_error = event;
  }
  std::chrono::microseconds poll_period() const override {
    return std::chrono::microseconds(poll_us.load(std::memory_order_relaxed));
  }

  // ---- link ---------------------------------------------------------------------
  void set_linked(bool on) {
    std::lock_guard lk(link_m);
    linked = on;
  }
  /// Opens the link and polls once, so that the state is whole before it
  /// says connected; returns the identification. Throws what open() and
  /// poll() throw (the caller closes).
  std::string open_link() {
    std::string id = p.open(*this);
    p.poll(Clock::now());
    set_linked(true);
    return id;
  }
  /// The link failed: close it (the worker reconnects).
  void drop_link(const std::string& why) {
    {
      std::lock_guard lk(link_m);  // waits for a stop being sent
      linked = false;
      p.close();
    }
    std::lock_guard lk(m);
    st.connected = false;
    st.last_error = why;
    ++st.errors;
  }
  void note_error(const std::string& e) {
    std::lock_guard lk(m);
    st.last_error = e;
    ++st.errors;
  }
  std::string not_connected(const std::string& step) const {
    return what + ": " + step + ": not connected (" +
           (st.last_error.empty() ? std::string("call connect() first") : st.last_error) + ")";
  }

  std::string cancelled(const TurntableCommand& c) const {
    return what + ": " + c.name() + ": cancelled by stop all";
  }

  // ---- the stop lane ------------------------------------------------------------
  void stop_lane() {
    std::unique_lock lk(m);
    for (;;) {
      stop_cv.wait(lk, [&] { return stopping || stop_requested; });
      if (stopping && !stop_requested) return;
      stop_requested = false;
      auto waiters = std::move(stop_waiters);
      stop_waiters.clear();
      lk.unlock();
      std::string err;
      bool sent = false;
      bool unlinked = false;  // sent while the link is down: owed all the same
      {
        std::lock_guard ll(link_m);
        if (linked) {
          sent = true;
          try {
            p.send_stop();
          } catch (const std::exception& e) {
            err = e.what();
          }
        } else {
          try {
            sent = unlinked = p.send_stop_unlinked();
          } catch (const std::exception&) {
          }
        }
      }
      lk.lock();
      if (!sent) err = not_connected("stop all");
      if (!sent || unlinked) stop_owed = true;  // sent by the worker as soon as the link is back
      if (!err.empty()) st.last_error = err;
      lk.unlock();
      for (auto& w : waiters)
        if (w) w(err);
      lk.lock();
    }
  }

  // ---- the worker -----------------------------------------------------------------
  /// Runs one command; "" or the error. Re-sends the stop after a command a
  /// stop overtook, on this thread, so nothing of it lands after the stop.
  std::string run_command(const TurntableCommand& c) {
    exec_gen = stop_gen.load(std::memory_order_acquire);
    std::string err;
    struct Executing {
      bool& f;
      explicit Executing(bool& b) : f(b) { f = true; }
      ~Executing() { f = false; }
    };
    try {
      Executing running(executing);
      p.execute(c);
    } catch (const LinkError& e) {
      err = e.what();
      drop_link(err);
      return err;
    } catch (const StopRaised& e) {
      err = e.what();
    } catch (const std::exception& e) {
      err = e.what();
      note_error(err);
    }
    if (c.kind != TurntableCommand::Kind::stop_all &&
        stop_gen.load(std::memory_order_acquire) != exec_gen) {
      if (err.empty()) err = cancelled(c);
      exec_gen = stop_gen.load(std::memory_order_acquire);
      try {
        p.execute({.kind = TurntableCommand::Kind::stop_all});
      } catch (const LinkError& e) {
        drop_link(e.what());
      } catch (const std::exception& e) {
        note_error(e.what());
      }
    }
    return err;
  }

  void run() {
    auto next_poll = Clock::now();
    auto backoff = opt.backoff_initial;
    std::unique_lock lk(m);
    while (!stopping) {
      if (!st.connected) {
        auto pending = std::move(queue);
        queue.clear();
        for (auto& q : pending) {
          const std::string e =
              q.stop_gen != stop_gen.load() ? cancelled(q.cmd) : not_connected(q.cmd.name());
          lk.unlock();
          if (q.done) q.done(e);
          lk.lock();
        }
        lk.unlock();
        try {
          std::string id = open_link();
          lk.lock();
          ident = std::move(id);
          st.connected = true;
          ++st.reconnects;
          backoff = opt.backoff_initial;
          next_poll = Clock::now();
          if (stop_owed) {
            stop_owed = false;
            lk.unlock();
            run_command({.kind = TurntableCommand::Kind::stop_all});
            lk.lock();
          }
        } catch (const std::exception& e) {
          p.close();
          lk.lock();
          st.last_error = e.what();
          ++st.errors;
          cv.wait_for(lk, backoff, [&] { return stopping; });
          backoff = std::min(backoff * 2, opt.backoff_max);
        }
        continue;
      }
      if (!queue.empty()) {
        Queued q = std::move(queue.front());
        queue.pop_front();
        const bool was_cancelled = q.stop_gen != stop_gen.load();
        lk.unlock();
        const std::string err = was_cancelled ? cancelled(q.cmd) : run_command(q.cmd);
        if (q.done) q.done(err);
        lk.lock();
        continue;
      }
      const auto period = std::chrono::microseconds(poll_us.load(std::memory_order_relaxed));
      if (Clock::now() >= next_poll) {
        lk.unlock();
        try {
          p.poll(Clock::now() + period);
        } catch (const LinkError& e) {
          drop_link(e.what());
        } catch (const std::exception& e) {
          note_error(e.what());
        }
        lk.lock();
        next_poll += period;
        // A poll that overran its slot (CANopen's services the bus for a
        // whole period) is followed at once, not a period later: waiting
        // would leave the bus unserviced and every other SYNC late. Missed
        // slots are not caught up.
        if (next_poll < Clock::now()) next_poll = Clock::now();
        continue;
      }
      cv.wait_until(lk, next_poll, [&] { return stopping || !queue.empty(); });
      next_poll = std::min(next_poll, Clock::now() + period);  // a shorter period takes effect now
    }
  }

  void submit(TurntableCommand c, Completion done) {
    std::unique_lock lk(m);
    if (!started) {
      const std::string e = not_connected(c.name());
      lk.unlock();
      if (done) done(e);
      return;
    }
    queue.push_back({std::move(c), std::move(done), stop_gen.load()});
    lk.unlock();
    cv.notify_all();
  }

  ~Impl() override {
    {
      std::lock_guard lk(m);
      stopping = true;
    }
    cv.notify_all();
    stop_cv.notify_all();
    if (worker.joinable()) worker.join();
    if (stopper.joinable()) stopper.join();
    std::lock_guard ll(link_m);
    linked = false;
    p.close();
  }
};

TurntableWorker::TurntableWorker(std::unique_ptr<TurntableProtocol> protocol, WorkerOptions opt)
    : protocol_(std::move(protocol)), impl_(std::make_unique<Impl>(*protocol_, opt)) {}

TurntableWorker::~TurntableWorker() = default;

void TurntableWorker::connect() {
  auto& I = *impl_;
  {
    std::lock_guard lk(I.m);
    if (I.started) return;
  }
  std::string last;
  auto backoff = I.opt.backoff_initial;
  const int attempts = std::max(1, I.opt.connect_attempts);
  for (int k = 0; k < attempts; ++k) {
    if (k > 0) {
      std::this_thread::sleep_for(backoff);
      backoff = std::min(backoff * 2, I.opt.backoff_max);
    }
    try {
      std::string id = I.open_link();
      {
        std::lock_guard lk(I.m);
        I.ident = std::move(id);
        I.st.connected = true;
        I.st.last_error.clear();
        I.started = true;
      }
      I.worker = std::thread([&I] { I.run(); });
      I.stopper = std::thread([&I] { I.stop_lane(); });
      return;
    } catch (const LinkError& e) {
      last = e.what();
      I.p.close();
    } catch (const std::exception&) {
      I.p.close();
      throw;  // a wrong table or configuration: retrying will not help
    }
  }
  if (attempts == 1) throw DriverError(last);
  throw DriverError(last + " (gave up after " + std::to_string(attempts) + " attempts)");
}

std::string TurntableWorker::identification() const {
  std::lock_guard lk(impl_->m);
  return impl_->ident;
}

std::string TurntableWorker::describe() const {
  return impl_->what;
}

using K = TurntableCommand::Kind;

void TurntableWorker::command_position(Axis a, double angle_rad, double speed_rad_s,
                                       Completion done) {
  impl_->submit({.kind = K::position, .axis = a, .angle_rad = angle_rad, .rate_rad_s = speed_rad_s},
                std::move(done));
}

void TurntableWorker::command_rate(Axis a, double rate_rad_s, Completion done) {
  impl_->submit({.kind = K::rate, .axis = a, .rate_rad_s = rate_rad_s}, std::move(done));
}

void TurntableWorker::command_off(Axis a, Completion done) {
  impl_->submit({.kind = K::off, .axis = a}, std::move(done));
}

void TurntableWorker::set_limits(Axis a, double max_rate_rad_s, double max_accel_rad_s2,
                                 Completion done) {
  impl_->submit({.kind = K::limits,
                 .axis = a,
                 .rate_rad_s = max_rate_rad_s,
                 .accel_rad_s2 = max_accel_rad_s2},
                std::move(done));
}

void TurntableWorker::clear_faults(Completion done) {
  impl_->submit({.kind = K::clear_faults}, std::move(done));
}

void TurntableWorker::stop_all(Completion done) {
  auto& I = *impl_;
  std::unique_lock lk(I.m);
  if (!I.started) {
    const std::string e = I.not_connected("stop all");
    lk.unlock();
    if (done) done(e);
    return;
  }
  I.stop_gen.fetch_add(1, std::memory_order_acq_rel);
  I.stop_waiters.push_back(std::move(done));
  I.stop_requested = true;
  lk.unlock();
  I.stop_cv.notify_one();
  I.cv.notify_all();
}

TurntableState TurntableWorker::state() const {
  std::lock_guard lk(impl_->m);
  return impl_->st;
}

void TurntableWorker::on_state(std::function<void(const TurntableState&)> cb) {
  std::lock_guard lk(impl_->m);
  impl_->state_cb = std::move(cb);
}

void TurntableWorker::set_poll_period(std::chrono::microseconds period) {
  impl_->poll_us = std::max<int64_t>(0, period.count());
  impl_->cv.notify_all();
}

}  // namespace rig::drivers
