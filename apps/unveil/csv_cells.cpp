#include "csv_cells.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "unveil/core/error.hpp"

namespace unveil::app {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double parse_real_cell(const std::string& text, const std::string& where, const char* column) {
  if (text == "nan") return std::numeric_limits<double>::quiet_NaN();
  if (text == "inf") return std::numeric_limits<double>::infinity();
  if (text == "-inf") return -std::numeric_limits<double>::infinity();
  char* end = nullptr;
  const double v = text.empty() ? 0.0 : std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v))
    throw Error(where + ": " + column + " '" + text + "' is not a number");
  return v;
}

std::uint64_t parse_whole_cell(const std::string& text, const std::string& where, const char* column) {
  if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string::npos)
    throw Error(where + ": " + column + " '" + text + "' is not a whole number");
  return std::stoull(text);
}

bool parse_flag_cell(const std::string& text, const std::string& where, const char* column) {
  if (text != "0" && text != "1") throw Error(where + ": " + column + " '" + text + "' is not 0 or 1");
  return text == "1";
}

}  // namespace unveil::app
