#pragma once
// Text put into an HTML page (the run report, the sweep page): <, >, & and " escaped.
#include <string>

namespace ugvreg {

inline std::string html_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

}  // namespace ugvreg
