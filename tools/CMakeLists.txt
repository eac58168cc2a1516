# Offline tools (host only). One add_subdirectory line per tool.
add_subdirectory(config)
add_subdirectory(hinf_gains)
