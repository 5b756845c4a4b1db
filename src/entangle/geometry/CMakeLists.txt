target_sources(entangle_lib PRIVATE rotation.cpp periodic_box.cpp segment_distance.cpp segment_grid.cpp bspline.cpp)
