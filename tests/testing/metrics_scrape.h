#pragma once
// The Prometheus endpoint of a test's affordd (`--metrics`), scraped over HTTP.

#include <gtest/gtest.h>
#include <httplib.h>

#include <map>
#include <sstream>
#include <string>

namespace afford::testing {

// "name{labels} value" lines of a scrape, by "name{labels}".
inline std::map<std::string, double> Samples(const std::string& text) {
  std::map<std::string, double> samples;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.rfind(' ');
    samples[line.substr(0, space)] = std::stod(line.substr(space + 1));
  }
  return samples;
}

inline std::string Scrape(const std::string& address) {
  const size_t colon = address.rfind(':');
  httplib::Client http(address.substr(0, colon), std::stoi(address.substr(colon + 1)));
  http.set_read_timeout(10, 0);
  auto response = http.Get("/metrics");
  EXPECT_TRUE(response) << "no answer from " << address;
  if (!response) return "";
  EXPECT_EQ(response->status, 200);
  return response->body;
}

}  // namespace afford::testing
