// The `corral` command-line tool.
#include <iostream>

#include "corral/apps/commands.h"

int main(int argc, char** argv) { return corral::RunMain(argc, argv, std::cout, std::cerr); }
