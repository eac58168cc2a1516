# Offline tools (host only). One add_subdirectory line per tool.
add_subdirectory(config)
add_subdirectory(hinf_gains)

# cmake --install: hinfctl (and its codec, next to it in lib/hinf-drive; hinfctl looks there).
include(GNUInstallDirs)
install(PROGRAMS hinfctl.py DESTINATION ${CMAKE_INSTALL_BINDIR} RENAME hinfctl)
install(FILES hinfproto.py DESTINATION ${CMAKE_INSTALL_LIBDIR}/hinf-drive)
