#pragma once
// The number of fields of an aggregate (a config struct), counted at compile time by
// brace-initialising it from ever more values convertible to anything. Code that must name every
// field of a config (a hash over it, a parser that reads it) static_asserts the count, so that a
// new field fails to compile there until it is handled.

#include <cstddef>
#include <utility>

namespace ugvreg {
namespace detail {

struct AnyField {
  template <typename T>
  operator T() const;  // declared only: used in unevaluated contexts
};

template <typename T, typename... A>
constexpr auto brace_initialisable(int) -> decltype(void(T{std::declval<A>()...}), true) {
  return true;
}
template <typename T, typename... A>
constexpr bool brace_initialisable(...) {
  return false;
}

}  // namespace detail

// The fields of aggregate T (members without a default member initializer count too; nested
// aggregates count as one field each).
template <typename T, typename... A>
constexpr std::size_t field_count() {
  if constexpr (detail::brace_initialisable<T, A..., detail::AnyField>(0))
    return field_count<T, A..., detail::AnyField>();
  else
    return sizeof...(A);
}

}  // namespace ugvreg
