// The subcommands of `idvr`. Each registers its options on the parent app and returns the
// function to run once parsing succeeded, so parse errors and runtime errors stay apart.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace idvr::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;  // returns the exit code; throws InputError / RenderError
};

Command addRenderCommand(CLI::App& parent);
Command addInfoCommand(CLI::App& parent);
Command addPhantomCommand(CLI::App& parent);
Command addCompareCommand(CLI::App& parent);
Command addResampleCommand(CLI::App& parent);
Command addVersionCommand(CLI::App& parent);

}  // namespace idvr::cli
