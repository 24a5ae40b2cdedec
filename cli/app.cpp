#include "cli/app.hpp"

#include "cli/command.hpp"

#include <lsproj/errors.hpp>
#include <lsproj/io.hpp>
#include <lsproj/version.hpp>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <iostream>

namespace lsproj::cli {

namespace {

constexpr const char* kFooter = R"(Formats by extension: .ply .xyz .txt .pts .csv .las .laz .e57
Exit codes: 0 ok, 2 usage, 3 bad input, 4 cannot write.
Run 'lsproj COMMAND --help' for a command's options; docs/ has a page per command.)";

// An interrupted run removes its temporaries, then dies of the signal as it would have.
extern "C" void on_fatal_signal(int sig) {
  remove_partial_outputs();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

bool is_success(const CLI::ParseError& e) {
  return e.get_name() == "CallForHelp" || e.get_name() == "CallForAllHelp" ||
         e.get_name() == "CallForVersion";
}

int run_parsed(const std::vector<Command>& commands) {
  for (const Command& c : commands)
    if (c.app->parsed()) return c.run();
  throw UsageError("no command given");
}

}  // namespace

int run(const std::vector<std::string>& argv) {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, on_fatal_signal);
  // A file-size limit (ulimit -f) then fails the write that crosses it (EFBIG: exit 4 with a message,
  // as a full disk does) instead of killing the process.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app("Least-squares projection of points onto raw point clouds, and the operations on it.",
               "lsproj");
  app.set_version_flag("--version", std::string("lsproj ") + kVersion);
  app.require_subcommand(1, 1);
  app.footer(kFooter);
  const std::vector<Command> commands = {add_info(app),    add_project(app),  add_thin(app),
                                         add_normals(app), add_register(app), add_curve(app),
                                         add_contour(app), add_surface(app),  add_demo(app),
                                         add_plan(app),    add_merge(app),    add_translate(app)};
  for (const Command& c : commands) c.app->footer(kFooter);
  try {
    const bool known = std::any_of(commands.begin(), commands.end(), [&](const Command& c) {
      return !argv.empty() && c.app->get_name() == argv[0];
    });
    if (!argv.empty() && !argv[0].empty() && argv[0][0] != '-' && !known)
      throw UsageError("unknown command '" + argv[0] + "'");
    std::vector<std::string> reversed(argv.rbegin(), argv.rend());
    app.parse(reversed);
    return run_parsed(commands);
  } catch (const CLI::ParseError& e) {
    if (is_success(e)) return app.exit(e, std::cout, std::cerr) == 0 ? kOk : kUsage;
    std::fprintf(stderr, "lsproj: %s\nRun 'lsproj --help' or 'lsproj COMMAND --help' for the options.\n",
                 e.what());
    return kUsage;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "lsproj: %s\nRun 'lsproj --help' or 'lsproj COMMAND --help' for the options.\n",
                 e.what());
    return kUsage;
  } catch (const InputError& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kBadInput;
  } catch (const OutputError& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kCannotWrite;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "lsproj: out of memory\n");
    return kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lsproj: %s\n", e.what());
    return kBadInput;
  }
}

}  // namespace lsproj::cli
