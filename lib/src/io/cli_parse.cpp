#include "unveil/io/cli_parse.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "unveil/core/error.hpp"

namespace unveil {

namespace {
bool parse_one(const std::string& tok, double& out) {
  if (tok.empty() || tok.size() > 64) return false;
  for (char c : tok) {
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
      return false;  // rejects spaces, "nan", "inf", hex floats
  }
  errno = 0;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end == tok.c_str() + tok.size() && errno == 0 && std::isfinite(out);
}
}  // namespace

double parse_number(const std::string& text, const std::string& what) {
  double v = 0.0;
  if (!parse_one(text, v)) throw Error(what + ": '" + quote_for_message(text) + "' is not a finite number");
  return v;
}

std::vector<double> parse_number_list(const std::string& text, std::size_t count, const std::string& what) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string tok = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    double v = 0.0;
    if (!parse_one(tok, v))
      throw Error(what + ": '" + quote_for_message(text) + "' is not a list of " + std::to_string(count) + " comma-separated finite numbers");
    out.push_back(v);
    if (out.size() > count) break;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (out.size() != count)
    throw Error(what + ": '" + quote_for_message(text) + "' has " + (out.size() > count ? "more" : std::to_string(out.size())) +
                " values, expected " + std::to_string(count));
  return out;
}

long parse_integer(const std::string& text, const std::string& what, long lo, double hi) {
  const double v = parse_number(text, what);
  if (v != std::floor(v) || v < static_cast<double>(lo) || v > hi)
    throw Error(what + ": '" + quote_for_message(text) + "' must be an integer >= " + std::to_string(lo));
  return static_cast<long>(v);
}

}  // namespace unveil
