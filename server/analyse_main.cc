// affordd-analyse WORK_DIR: affordd's child process for one uploaded mesh
// (service/isolated_analysis.h). Not meant to be run by hand.

#include <iostream>

#include "service/isolated_analysis.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: affordd-analyse WORK_DIR (started by affordd for each uploaded mesh)\n";
    return 2;
  }
  return afford::RunAnalysisChild(argv[1]);
}
