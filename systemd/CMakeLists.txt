# systemd units, the service user and the example configuration.
#   cmake --install build [--prefix /usr]   then: systemd-sysusers; systemctl daemon-reload
# The units name the installed binaries; the configuration is read from
# RIGD_CONFIG (default /etc/rigd/rigd.toml), beside which the commented
# example is installed as rigd.toml.example.
set(RIGD_CONFIG "/etc/rigd/rigd.toml" CACHE STRING "configuration file rigd.service passes to rigd")
get_filename_component(RIGD_CONFIG_DIR ${RIGD_CONFIG} DIRECTORY)
foreach(unit rigd.service rigsim.service)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${unit} text)
  string(REPLACE "/usr/local/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" text "${text}")
  string(REPLACE "/etc/rigd/rigd.toml" "${RIGD_CONFIG}" text "${text}")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${unit} "${text}")
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${unit} DESTINATION lib/systemd/system)
endforeach()
install(FILES rigd.sysusers DESTINATION lib/sysusers.d RENAME rigd.conf)
install(FILES rigd.toml DESTINATION ${RIGD_CONFIG_DIR} RENAME rigd.toml.example)
install(FILES ${PROJECT_SOURCE_DIR}/proto/control.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
