# Run at build time (tools/CMakeLists.txt): writes OUT with the git commit of SRC and whether its
# tracked files were modified; the file is touched only when its text changes, so a rebuild
# recompiles provenance.cpp only after a commit.
execute_process(COMMAND git -C "${SRC}" rev-parse --short=12 HEAD RESULT_VARIABLE rc OUTPUT_VARIABLE commit
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
set(modified 0)
if(NOT rc EQUAL 0 OR commit STREQUAL "")
  set(commit unknown)
else()
  execute_process(COMMAND git -C "${SRC}" status --porcelain --untracked-files=no RESULT_VARIABLE rc2
                  OUTPUT_VARIABLE changes ERROR_QUIET)
  if(rc2 EQUAL 0 AND NOT changes STREQUAL "")
    set(modified 1)
  endif()
endif()
file(WRITE "${OUT}.tmp" "#define UGVREG_GIT_COMMIT \"${commit}\"\n#define UGVREG_GIT_MODIFIED ${modified}\n")
configure_file("${OUT}.tmp" "${OUT}" COPYONLY)
file(REMOVE "${OUT}.tmp")
