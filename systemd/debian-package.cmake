# The Debian package (CPack's DEB generator), from the install rules of the
# whole tree with prefix /usr: binaries in /usr/bin, units, sysusers and
# tmpfiles snippets in /lib, the configuration in /etc/rigd (conffiles).
#   cmake --build build && cpack --config build/CPackConfig.cmake   -> build/package/rigd_*.deb
#   apt install ./build/package/rigd_<version>_<arch>.deb
# Depends: the shared libraries the binaries link (dpkg-shlibdeps) and the
# programs they run: gnuplot (report figures); the maintainer scripts
# (systemd/debian/) run systemd-sysusers and systemd-tmpfiles.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rigd)
set(CPACK_PACKAGE_CONTACT "rigd maintainers <rigd@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "IMU calibration daemon for a three-axis turntable")
string(CONCAT CPACK_DEBIAN_PACKAGE_DESCRIPTION
       "rigd runs systematic calibrations of a strapdown IMU on a three-axis\n"
       "turntable (Modbus or CANopen), records each run and solves it. Includes\n"
       "rigctl (control client), rigcal (offline solver) and rigsim (emulated\n"
       "rig, optional rigsim.service for hardware-in-the-loop tests).")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGE_DIRECTORY ${CMAKE_BINARY_DIR}/package)
# Install with DESTDIR and the real prefix, so the units name /usr/bin.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "gnuplot-nox | gnuplot, systemd")
get_filename_component(config_dir ${RIGD_CONFIG} DIRECTORY)
file(WRITE ${CMAKE_BINARY_DIR}/debian/conffiles "${RIGD_CONFIG}\n${config_dir}/rigd.toml.example\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_BINARY_DIR}/debian/conffiles ${CMAKE_CURRENT_LIST_DIR}/debian/postinst
    ${CMAKE_CURRENT_LIST_DIR}/debian/prerm ${CMAKE_CURRENT_LIST_DIR}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)
