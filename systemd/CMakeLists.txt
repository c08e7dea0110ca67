# systemd units and the example configuration.
install(FILES rigd.service rigsim.service DESTINATION lib/systemd/system)
install(FILES rigd.toml DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/rigd RENAME rigd.toml.example)
install(FILES ${PROJECT_SOURCE_DIR}/proto/control.md DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
