// The cells of the CSV rows the commands write and `unveil merge` reads back: each parser takes
// the cell's text and `where` (FILE:LINE) and throws Error naming it and the column on anything
// else than what the writers produce.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace unveil::app {

/// The comma-separated cells of one line (a trailing comma gives a last, empty cell).
std::vector<std::string> split_csv_line(const std::string& line);
/// A real number, or "nan", "inf", "-inf" as the writers print the non-finite values.
double parse_real_cell(const std::string& text, const std::string& where, const char* column);
/// A whole number of at most 19 digits.
std::uint64_t parse_whole_cell(const std::string& text, const std::string& where, const char* column);
/// "0" or "1".
bool parse_flag_cell(const std::string& text, const std::string& where, const char* column);

}  // namespace unveil::app
