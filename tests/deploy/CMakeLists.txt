# Deployment (issue 18): the install prefix reaches the units (fast), and
# the Debian package installed and run in a booted Debian 12 container
# (slow; root; the debootstrap root is cached in this folder of the build
# tree after the first run).
add_test(NAME deploy_install_prefix
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_prefix_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(deploy_install_prefix PROPERTIES TIMEOUT 60)
add_test(NAME deploy_container COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/container_test.sh
                                       ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/container)
set_tests_properties(deploy_container PROPERTIES LABELS slow SKIP_RETURN_CODE 77 TIMEOUT 1200
                                                 RUN_SERIAL ON)
