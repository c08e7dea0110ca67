"""Shared by the python-can tests: start `rigsim serve` with its IMU on a
loopback socketcand port, and connect python-can's socketcand client to it."""
import subprocess, time
import can


def serve(rigsim, port, rate_hz, time_scale, duration_s):
    return subprocess.Popen([rigsim, "serve", "--modbus", f"modbus-tcp:127.0.0.1:{port+1}",
                             "--imu", f"socketcand:127.0.0.1:{port}:can0", "--imu-rate",
                             str(rate_hz), "--time-scale", str(time_scale), "--duration",
                             str(duration_s)])


def connect(port):
    for _ in range(100):
        try:
            return can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0")
        except Exception:
            time.sleep(0.05)
    raise AssertionError("could not connect to the emulator's socketcand server")
