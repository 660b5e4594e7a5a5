#pragma once
// The one exception type for configuration that breaks a documented rule, and the one way to
// raise it. Both libraries validate a config once, where it enters (the function that takes it
// from a caller), with the config's own IsValid(std::string* why); the tools turn the exception
// into a message that names the file the config came from.

#include <stdexcept>
#include <string>

namespace ugvreg {

// A setting (or an argument that plays the part of one) outside its documented range, or two
// settings that contradict each other. Derives from std::invalid_argument so that callers which
// catch the standard type keep working.
class ConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws ConfigError("<what>: <why>") unless config.IsValid(&why).
template <typename Config>
void validate(const Config& config, const std::string& what) {
  std::string why;
  if (!config.IsValid(&why)) throw ConfigError(what + ": " + why);
}

}  // namespace ugvreg

// A precondition on a public function's arguments: throws ugvreg::ConfigError naming the
// function and the broken rule. For the caller's mistakes, never for the library's own
// invariants (those are assert()s).
#define UGVREG_EXPECTS(condition, message)                                              \
  do {                                                                                  \
    if (!(condition))                                                                   \
      throw ::ugvreg::ConfigError(std::string(__func__) + ": " + std::string(message)); \
  } while (false)
