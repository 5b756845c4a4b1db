target_sources(entangle_lib PRIVATE beam_element.cpp section_quadrature.cpp)
