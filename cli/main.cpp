// idvr / idvr-reference: the command-line front end. Exit codes: 0 ok, 1 failed while rendering,
// 2 bad input or usage, 128 + signal when interrupted.
#include <cstdio>
#include <exception>
#include <new>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "idvr/error.hpp"
#include "idvr/render.hpp"

namespace {

void printError(const std::string& message) {
  std::fprintf(stderr, "idvr: error: %s\n", message.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  using namespace idvr;
  cli::installSignalHandlers();

  CLI::App app{std::string("Importance-driven volume rendering (backend: ") + backendName() + ")",
               "idvr"};
  app.require_subcommand(1, 1);
  app.footer("Run 'idvr SUBCOMMAND --help' for the options of each subcommand.");
  const std::vector<cli::Command> commands = {
      cli::addRenderCommand(app),  cli::addInfoCommand(app),     cli::addPhantomCommand(app),
      cli::addCompareCommand(app), cli::addResampleCommand(app), cli::addVersionCommand(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    printError(std::string(e.what()) + " (run with --help for usage)");
    return kExitBadInput;
  }

  try {
    for (const cli::Command& command : commands)
      if (command.app->parsed()) return command.run();
    return kExitBadInput;  // unreachable: require_subcommand(1, 1)
  } catch (const cli::Interrupted& e) {
    return e.exitCode;
  } catch (const InputError& e) {
    printError(e.what());
    return kExitBadInput;
  } catch (const RenderError& e) {
    printError(std::string("rendering failed: ") + e.what());
    return kExitRenderFailed;
  } catch (const std::bad_alloc&) {
    printError("out of memory");
    return kExitRenderFailed;
  } catch (const std::exception& e) {
    printError(std::string("unexpected failure: ") + e.what());
    return kExitRenderFailed;
  }
}
