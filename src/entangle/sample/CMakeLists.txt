target_sources(entangle_lib PRIVATE random_line.cpp sample_stats.cpp periodic_conditions.cpp)
