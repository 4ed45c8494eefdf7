#pragma once
// A small command-line parser shared by the CLIs: positional words, `--flag VALUE` or
// `--flag=VALUE` options, and boolean switches, in any order.

#include <map>
#include <set>
#include <string>
#include <vector>

namespace afford::client {

struct CliArgs {
  std::vector<std::string> positional;
  std::map<std::string, std::string> options;  // without the leading dashes
  std::set<std::string> switches;

  bool Has(const std::string& name) const { return switches.count(name) || options.count(name); }
  std::string Get(const std::string& name, const std::string& fallback = "") const {
    auto it = options.find(name);
    return it == options.end() ? fallback : it->second;
  }
};

// `switch_names` take no value. Returns false and sets `error` for a value-taking option at the
// end of the line.
bool ParseCliArgs(int argc, char** argv, const std::set<std::string>& switch_names, CliArgs& out,
                  std::string& error);

}  // namespace afford::client
