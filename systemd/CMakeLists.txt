# systemd units and the example configuration (filled in by the daemon issue).
