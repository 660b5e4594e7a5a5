# ugvreg_set_warnings(<target>): the project's one warnings policy, applied per target.
function(ugvreg_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough)
endfunction()

# ugvreg_forbid_link(<target> <forbidden>): fail the configure step if <target>
# links <forbidden>, directly or through its public interface. The localizer must
# run unmodified on real robot logs, so it must never depend on the simulator.
function(ugvreg_forbid_link target forbidden)
  get_target_property(libs ${target} LINK_LIBRARIES)
  get_target_property(ilibs ${target} INTERFACE_LINK_LIBRARIES)
  foreach(lib IN LISTS libs ilibs)
    if(lib MATCHES "^(${forbidden})$")
      message(FATAL_ERROR "${target} must not link ${lib}")
    endif()
  endforeach()
endfunction()
