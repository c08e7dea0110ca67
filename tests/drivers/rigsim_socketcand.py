"""Shared by the python-can tests: start `rigsim serve` with its IMU on a
loopback socketcand port, and connect python-can's socketcand client to it.
Ports come from the kernel (bind to port 0), and the client connects only
once the server accepts: python-can's constructor retries a refused
connection for good, so a server that failed to start must not reach it."""
import socket, subprocess, time
import can


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(rigsim, rate_hz, time_scale, duration_s):
    """Starts the emulator; returns (process, socketcand port)."""
    port = free_port()
    srv = subprocess.Popen([rigsim, "serve", "--modbus", f"modbus-tcp:127.0.0.1:{free_port()}",
                            "--imu", f"socketcand:127.0.0.1:{port}:can0", "--imu-rate",
                            str(rate_hz), "--time-scale", str(time_scale), "--duration",
                            str(duration_s)])
    return srv, port


def connect(srv, port, timeout_s=10.0):
    end = time.time() + timeout_s
    while True:
        if srv.poll() is not None:
            raise AssertionError(f"rigsim serve exited ({srv.returncode}) before it served")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                break
        except OSError:
            if time.time() > end:
                raise AssertionError(f"the emulator's socketcand server on port {port} "
                                     f"did not accept within {timeout_s:g} s")
            time.sleep(0.05)
    return can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
