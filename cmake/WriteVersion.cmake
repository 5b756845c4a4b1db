# Writes OUT from IN with the version and the git commit of SOURCE_DIR as of now, at every
# build (a target runs it): the commit recorded in every output folder is that of the code
# built, with "-dirty" when tracked files differ from it. OUT is rewritten only when its
# content changes, so an unchanged commit rebuilds nothing.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${SOURCE_DIR}
  OUTPUT_VARIABLE ENTANGLE_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
  RESULT_VARIABLE rev_status)
if(NOT rev_status EQUAL 0 OR NOT ENTANGLE_GIT_COMMIT)
  set(ENTANGLE_GIT_COMMIT "unknown")
else()
  execute_process(COMMAND git status --porcelain --untracked-files=no
    WORKING_DIRECTORY ${SOURCE_DIR}
    OUTPUT_VARIABLE changes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(changes)
    string(APPEND ENTANGLE_GIT_COMMIT "-dirty")
  endif()
endif()
set(PROJECT_VERSION ${VERSION})
configure_file(${IN} ${OUT} @ONLY)
