# systemd units, the service user, its directories and the configuration.
#   cmake --install build [--prefix /usr]   then: systemd-sysusers; systemd-tmpfiles --create;
#                                            systemctl daemon-reload
# or build the Debian package (debian-package.cmake): cpack --config build/CPackConfig.cmake
# The units name the installed binaries and documentation under the prefix
# given at install time (not at configure time): the sources say /usr/local,
# which the install step replaces. With prefix /usr the units and snippets go
# to /lib (Debian 12's systemd paths), otherwise under the prefix (systemd
# reads /usr/local/lib/systemd/system too). The configuration is read from
# RIGD_CONFIG (default /etc/rigd/rigd.toml); the commented example is
# installed beside it as rigd.toml.example, and as rigd.toml itself when
# there is none yet (an operator's configuration is never overwritten).
set(RIGD_CONFIG "/etc/rigd/rigd.toml" CACHE STRING "configuration file rigd.service passes to rigd")
get_filename_component(RIGD_CONFIG_DIR ${RIGD_CONFIG} DIRECTORY)
set(RIGD_UNIT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/rigd.service ${CMAKE_CURRENT_SOURCE_DIR}/rigsim.service)
install(CODE "
  set(prefix \"\${CMAKE_INSTALL_PREFIX}\")
  if(prefix STREQUAL \"/usr\")
    set(lib /lib)
  else()
    set(lib \"\${prefix}/lib\")
  endif()
  foreach(unit ${RIGD_UNIT_SOURCES})
    get_filename_component(name \${unit} NAME)
    file(READ \${unit} text)
    string(REPLACE \"/usr/local/bin/\" \"\${prefix}/${CMAKE_INSTALL_BINDIR}/\" text \"\${text}\")
    string(REPLACE \"/usr/local/share/doc/rigd/\" \"\${prefix}/${CMAKE_INSTALL_DOCDIR}/\" text \"\${text}\")
    string(REPLACE \"/etc/rigd/rigd.toml\" \"${RIGD_CONFIG}\" text \"\${text}\")
    file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/installed/\${name}\" \"\${text}\")
    file(INSTALL DESTINATION \"\${lib}/systemd/system\" TYPE FILE
         FILES \"${CMAKE_CURRENT_BINARY_DIR}/installed/\${name}\")
  endforeach()
  file(INSTALL DESTINATION \"\${lib}/sysusers.d\" TYPE FILE
       FILES \"${CMAKE_CURRENT_SOURCE_DIR}/rigd.sysusers\" RENAME rigd.conf)
  file(INSTALL DESTINATION \"\${lib}/tmpfiles.d\" TYPE FILE
       FILES \"${CMAKE_CURRENT_SOURCE_DIR}/rigd.tmpfiles\" RENAME rigd.conf)
  file(INSTALL DESTINATION \"\${lib}/sysctl.d\" TYPE FILE
       FILES \"${CMAKE_CURRENT_SOURCE_DIR}/rigd.sysctl\" RENAME 50-rigd.conf)
  file(INSTALL DESTINATION \"${RIGD_CONFIG_DIR}\" TYPE FILE
       FILES \"${CMAKE_CURRENT_SOURCE_DIR}/rigd.toml\" RENAME rigd.toml.example)
  if(NOT EXISTS \"\$ENV{DESTDIR}${RIGD_CONFIG}\")
    get_filename_component(config_name \"${RIGD_CONFIG}\" NAME)
    file(INSTALL DESTINATION \"${RIGD_CONFIG_DIR}\" TYPE FILE
         FILES \"${CMAKE_CURRENT_SOURCE_DIR}/rigd.toml\" RENAME \${config_name})
  endif()
")
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/proto/control.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
