#include "backends.h"

#include "util/errors.h"

#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

namespace flowscene {

namespace {

std::string program(const char* env, const char* fallback) {
  const char* v = std::getenv(env);
  return v && *v ? v : fallback;
}

// Runs argv in cwd with stdout and stderr sent to log; returns the exit status.
int run_process(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                const std::filesystem::path& log) {
  pid_t pid = fork();
  if (pid < 0) throw RunError("cannot start " + argv[0]);
  if (pid == 0) {
    int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    if (!cwd.empty() && chdir(cwd.c_str()) != 0) _exit(126);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

BackendRun run_renderer(const std::string& name, const std::vector<std::string>& argv,
                        const std::filesystem::path& cwd, const std::filesystem::path& out_png) {
  std::filesystem::path log = out_png;
  log.replace_extension(".log");
  std::error_code ec;
  std::filesystem::remove(out_png, ec);
  auto start = std::chrono::steady_clock::now();
  int rc = run_process(argv, cwd, log);
  BackendRun run;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (rc == 127) throw RunError(name + ": cannot run '" + argv[0] + "' (is it installed? see scripts/install-deps.sh)");
  if (rc != 0) throw RunError(name + " failed with exit status " + std::to_string(rc) + "; see " + log.string());
  if (!std::filesystem::exists(out_png))
    throw RunError(name + " wrote no image " + out_png.string() + "; see " + log.string());
  return run;
}

}  // namespace

BackendRun render_with_blender(const std::filesystem::path& manifest, const std::filesystem::path& out_png) {
  const std::filesystem::path addon = program("FLOWSCENE_BLENDER_ADDON_DIR", FLOWSCENE_BLENDER_ADDON_DIR);
  std::vector<std::string> argv = {program("FLOWSCENE_BLENDER", "blender"),
                                   "-b",
                                   "--factory-startup",
                                   "--python-exit-code",
                                   "1",
                                   "--python",
                                   (addon / "render_headless.py").string(),
                                   "--",
                                   "--manifest",
                                   std::filesystem::absolute(manifest).string(),
                                   "--out",
                                   std::filesystem::absolute(out_png).string()};
  return run_renderer("blender", argv, {}, out_png);
}

BackendRun render_with_povray(const std::filesystem::path& scene_dir, const std::filesystem::path& out_png, int width,
                              int height, int aa_depth, bool transparent) {
  // POV-Ray's default I/O restrictions allow reading only below the working folder,
  // so it runs inside OUT/povray where the scene's includes and df3 files are.
  std::vector<std::string> argv = {program("FLOWSCENE_POVRAY", "povray"),
                                   "+Iscene.pov",
                                   "+O" + std::filesystem::absolute(out_png).string(),
                                   "+W" + std::to_string(width),
                                   "+H" + std::to_string(height),
                                   "+FN8",
                                   "-D",
                                   "-V",
                                   "+A0.0",
                                   "+AM1",
                                   "+R" + std::to_string(aa_depth),
                                   "-J",
                                   transparent ? "Output_Alpha=on" : "Output_Alpha=off",
                                   "File_Gamma=sRGB"};
  return run_renderer("povray", argv, scene_dir / "povray", out_png);
}

}  // namespace flowscene
