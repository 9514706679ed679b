/// @file
/// Strict parsing of the numbers and number lists given on the command line.
#pragma once
#include <string>
#include <vector>

namespace unveil {

/// Parses one finite decimal number (the whole text, no trailing characters); throws Error
/// naming `what` otherwise.
double parse_number(const std::string& text, const std::string& what);

/// Parses exactly `count` comma-separated finite numbers, e.g. "0.1,-2,3e-3"; throws Error naming
/// `what` (such as "--roi") and the text on any other input.
std::vector<double> parse_number_list(const std::string& text, std::size_t count, const std::string& what);

/// Parses one integer in [lo, hi] written as a decimal number (parse_number, so "1e3" is 1000);
/// throws Error "WHAT: 'TEXT' must be an integer >= LO" for a fraction or a value out of range.
long parse_integer(const std::string& text, const std::string& what, long lo, double hi);

}  // namespace unveil
