#include "client/cli_args.h"

namespace afford::client {

bool ParseCliArgs(int argc, char** argv, const std::set<std::string>& switch_names, CliArgs& out,
                  std::string& error) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.size() < 3 || arg.rfind("--", 0) != 0) {
      out.positional.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    const size_t eq = name.find('=');
    if (eq != std::string::npos) {
      out.options[name.substr(0, eq)] = name.substr(eq + 1);
    } else if (switch_names.count(name)) {
      out.switches.insert(name);
    } else if (i + 1 < argc) {
      out.options[name] = argv[++i];
    } else {
      error = "--" + name + " needs a value";
      return false;
    }
  }
  return true;
}

}  // namespace afford::client
