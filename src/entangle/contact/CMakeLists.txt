target_sources(entangle_lib PRIVATE contact_law.cpp contact_element.cpp detection.cpp contact_set.cpp)
