target_sources(entangle_lib PRIVATE run.cpp restart.cpp study.cpp remaining_time.cpp)
