add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(av2)
add_subdirectory(cli)
