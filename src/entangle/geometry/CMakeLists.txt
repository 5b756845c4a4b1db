target_sources(entangle_lib PRIVATE rotation.cpp)
