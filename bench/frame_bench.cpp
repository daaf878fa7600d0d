#include "frame_bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#define GL_GLEXT_PROTOTYPES
#include <GLFW/glfw3.h>
#include <GL/gl.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <nlohmann/json.hpp>

#include "gui/fonts.h"
#include "gui/gui_app.h"
#include "gui/view3d.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/scene_run.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::bench {
namespace {

namespace fs = std::filesystem;
using namespace pliant::haptics;
using Clock = std::chrono::steady_clock;

constexpr int kWidth = 1280;
constexpr int kHeight = 800;
constexpr double kTargetFrameS = 1.0 / 60.0;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(std::floor(q * (v.size() - 1) + 0.5)));
  return v[i];
}
double Median(std::vector<double> v) { return Percentile(std::move(v), 0.5); }

// The default scene (marked "default", else the first by name) with its demo script (for the
// start pose the live target holds).
bool LoadDefaultScene(SceneSpec* spec, LoadedScene* loaded, StylusScript* script, std::string* error) {
  const fs::path dir = fs::path(PLIANT_SOURCE_ASSET_DIR) / "scenes";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) return (*error = "no scenes in " + dir.string(), false);
  fs::path chosen = files.front();
  for (const fs::path& f : files) {
    SceneSpec s;
    if (ParseSceneFile(f.string(), &s).ok() && s.is_default) {
      chosen = f;
      break;
    }
  }
  core::Status st = ParseSceneFile(chosen.string(), spec);
  if (!st.ok()) return (*error = st.message(), false);
  const fs::path scripts = fs::path(PLIANT_SOURCE_ASSET_DIR) / "scripts";
  fs::path sp = scripts / (chosen.stem().string() + ".json");
  if (!fs::exists(sp)) sp = scripts / (chosen.stem().string() + "-good.json");
  st = ParseStylusScriptFile(sp.string(), script);
  if (!st.ok()) return (*error = st.message(), false);
  st = LoadScene(*spec, loaded);
  if (!st.ok()) return (*error = st.message(), false);
  return true;
}

struct Phase {
  bool rendering = false;
  double seconds = 0.0;
  std::int64_t ticks = 0, overruns = 0;
  double jitter_p50_s = 0.0, jitter_p99_s = 0.0, jitter_max_s = 0.0;
  bool fifo = false;
  std::vector<double> frame_s;  // rendering: every frame's wall time (render + glFinish)
  std::string error;
};

// The app's window: GLFW, GL 3.3 core, ImGui with the app's fonts, the 3D view on the scene.
struct Window {
  GLFWwindow* window = nullptr;
  std::unique_ptr<app::gui::View3D> view;
  bool Open(const LoadedScene& scene, std::string* error) {
    if (!glfwInit()) return (*error = "glfwInit failed", false);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    window = glfwCreateWindow(kWidth, kHeight, "pliant_bench frame", nullptr, nullptr);
    if (window == nullptr) return (*error = "cannot create an OpenGL 3.3 core window", false);
    glfwMakeContextCurrent(window);
    glfwSwapInterval(0);  // measure the frame, not the display's refresh
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui::StyleColorsDark();
    const fs::path locale = fs::path(PLIANT_BENCH_LOCALE_DIR);
    if (core::Status s = app::gui::LoadAppFonts(locale.string(), app::gui::kAppFontSizePx); !s.ok())
      std::cerr << "pliant_bench frame: warning: " << s.message() << "\n";
    ImGui_ImplGlfw_InitForOpenGL(window, false);
    ImGui_ImplOpenGL3_Init("#version 330 core");
    view = std::make_unique<app::gui::View3D>();
    if (core::Status s = view->Init(); !s.ok()) return (*error = "3D view: " + s.message(), false);
    view->SetScene(scene);
    return true;
  }
  // One frame as the trainee screen draws it: the 3D view with the rod in a window, a side panel
  // with text and the force trace, the status bar; rendered, finished and swapped.
  void Frame(const RodShapeFrame& shape, const std::vector<float>& forces) {
    glfwPollEvents();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    const float panel_w = 320.0f, top = 50.0f, status_h = 34.0f;
    const float view_w = kWidth - panel_w, view_h = kHeight - top - status_h;
    app::gui::ViewFrame vf;
    vf.has_rod = shape.tick >= 0;
    vf.rod = shape;
    vf.has_stylus = vf.has_rod;
    vf.stylus = shape.handle;
    view->Render(vf, static_cast<int>(view_w), static_cast<int>(view_h - 20));
    ImGui::SetNextWindowPos(ImVec2(0, top));
    ImGui::SetNextWindowSize(ImVec2(view_w, view_h));
    ImGui::Begin("view", nullptr, ImGuiWindowFlags_NoDecoration);
    view->DrawImGui(view_w - 16, view_h - 20);
    ImGui::End();
    ImGui::SetNextWindowPos(ImVec2(view_w, top));
    ImGui::SetNextWindowSize(ImVec2(panel_w, view_h));
    ImGui::Begin("panel", nullptr, ImGuiWindowFlags_NoDecoration);
    ImGui::TextWrapped("Explore the cavity floor and the four walls with a light touch.");
    ImGui::Text("tick %lld", static_cast<long long>(shape.tick));
    ImGui::PlotLines("##force", forces.data(), static_cast<int>(forces.size()), 0, nullptr, 0.0f, 1.0f,
                     ImVec2(panel_w - 20, 120));
    ImGui::ProgressBar(0.4f);
    ImGui::End();
    ImGui::Render();
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(window, &fw, &fh);
    glViewport(0, 0, fw, fh);
    glClearColor(0.08f, 0.09f, 0.10f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    glfwSwapBuffers(window);
    glFinish();
  }
  ~Window() {
    if (window == nullptr) return;
    view.reset();
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(window);
    glfwTerminate();
  }
};

// The default scene on the real-time servo thread for `seconds`, the simulated device following
// a live target held at the script's start pose; the UI thread renders frames meanwhile when
// `window` is given, else sleeps.
Phase RunPhase(const SceneSpec& spec, const LoadedScene& scene, const StylusScript& script, double seconds,
               Window* window) {
  Phase p;
  p.rendering = window != nullptr;
  p.seconds = seconds;
  LiveTarget start;
  start.pose.position_m = script.start_position_m;
  start.pose.rotation = script.start_rotation.toRotationMatrix();
  LatestValue<LiveTarget> target(start);
  LatestValue<RodShapeFrame> shape;
  SceneRunOptions o = DefaultRunOptions(spec);
  o.device = DeviceKind::kSimulated;
  o.realtime = true;
  o.max_ticks = static_cast<std::int64_t>(seconds * o.rate_hz);
  o.live.target = &target;
  o.live.shape = &shape;
  SceneRunResult r;
  core::Status st;
  std::atomic<bool> done{false};
  std::thread servo([&] {
    st = RunScene(scene, script, o, &r);
    done = true;
  });
  std::vector<float> forces(200, 0.0f);
  RodShapeFrame frame;
  std::size_t k = 0;
  while (!done.load()) {
    if (window == nullptr) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    const auto t0 = Clock::now();
    shape.TryLoad(&frame);
    forces[k % forces.size()] = static_cast<float>(0.5 + 0.4 * std::sin(0.05 * static_cast<double>(k)));
    ++k;
    window->Frame(frame, forces);
    p.frame_s.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  servo.join();
  if (!st.ok()) {
    p.error = st.message();
    return p;
  }
  p.ticks = r.summary.ticks();
  p.overruns = r.stats.total.overruns;
  const DurationPercentiles j = r.summary.period_jitter(o.rate_hz);
  p.jitter_p50_s = j.p50_ns * 1e-9;
  p.jitter_p99_s = j.p99_ns * 1e-9;
  p.jitter_max_s = j.max_ns * 1e-9;
  p.fifo = r.stats.fifo;
  return p;
}

}  // namespace

int RunFrameBench(bool json, bool quick, std::ostream& out, bool long_phases) {
  if (!app::gui::DisplayAvailable()) {
    std::cerr << "pliant_bench frame: skipped: no display (DISPLAY is not set); run it under "
                 "xvfb-run -a -s '-screen 0 1280x800x24' pliant_bench frame\n";
    if (json) out << nlohmann::json({{"skipped", "no display"}}).dump(2) << "\n";
    return 0;
  }
  SceneSpec spec;
  LoadedScene scene;
  StylusScript script;
  std::string error;
  if (!LoadDefaultScene(&spec, &scene, &script, &error)) {
    std::cerr << "pliant_bench frame: " << error << "\n";
    return 2;
  }
  Window window;
  if (!window.Open(scene, &error)) {
    std::cerr << "pliant_bench frame: " << error << "\n";
    return 4;
  }
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const char* gl_version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  // Warm-up: shaders compiled, the atlas uploaded, the first frames' allocations done.
  {
    RodShapeFrame none;
    std::vector<float> f(200, 0.0f);
    for (int i = 0; i < 30; ++i) window.Frame(none, f);
  }
  // Repeats alternate the phases (idle UI, rendering UI) so drift hits both alike.
  const int repeats = quick || long_phases ? 1 : 3;
  const double seconds = quick ? 1.0 : long_phases ? 30.0 : 5.0;
  std::vector<Phase> idle, busy;
  for (int i = 0; i < repeats; ++i) {
    idle.push_back(RunPhase(spec, scene, script, seconds, nullptr));
    busy.push_back(RunPhase(spec, scene, script, seconds, &window));
  }
  for (const Phase& p : idle)
    if (!p.error.empty()) return (std::cerr << "pliant_bench frame: " << p.error << "\n", 3);
  for (const Phase& p : busy)
    if (!p.error.empty()) return (std::cerr << "pliant_bench frame: " << p.error << "\n", 3);

  // Medians of the repeats.
  auto med = [](const std::vector<Phase>& ps, auto f) {
    std::vector<double> v;
    for (const Phase& p : ps) v.push_back(f(p));
    return Median(v);
  };
  auto med_int = [&](const std::vector<Phase>& ps, auto f) { return std::llround(med(ps, f)); };
  const double frame_p50 = med(busy, [](const Phase& p) { return Percentile(p.frame_s, 0.5); });
  const double frame_p95 = med(busy, [](const Phase& p) { return Percentile(p.frame_s, 0.95); });
  const double frame_max = med(busy, [](const Phase& p) { return Percentile(p.frame_s, 1.0); });
  const double frames = med(busy, [](const Phase& p) { return static_cast<double>(p.frame_s.size()); });
  auto servo_json = [&](const std::vector<Phase>& ps) {
    return nlohmann::json{
        {"seconds", seconds},
        {"repeats", static_cast<int>(ps.size())},
        {"ticks", med_int(ps, [](const Phase& p) { return static_cast<double>(p.ticks); })},
        {"period_jitter_p50_ns", med_int(ps, [](const Phase& p) { return p.jitter_p50_s * 1e9; })},
        {"period_jitter_p99_ns", med_int(ps, [](const Phase& p) { return p.jitter_p99_s * 1e9; })},
        {"period_jitter_max_ns", med_int(ps, [](const Phase& p) { return p.jitter_max_s * 1e9; })},
        {"overruns", med_int(ps, [](const Phase& p) { return static_cast<double>(p.overruns); })},
        {"overruns_per_repeat", [&] {
           nlohmann::json a = nlohmann::json::array();
           for (const Phase& p : ps) a.push_back(p.overruns);
           return a;
         }()},
        {"sched_fifo", ps.front().fifo}};
  };
  const nlohmann::json idle_j = servo_json(idle), busy_j = servo_json(busy);
  const double overruns_added = static_cast<double>(busy_j["overruns"].get<long long>() - idle_j["overruns"].get<long long>());
  if (json) {
    nlohmann::json j;
    j["scene"] = spec.name;
    j["renderer"] = renderer ? renderer : "?";
    j["gl_version"] = gl_version ? gl_version : "?";
    j["size"] = {kWidth, kHeight};
    j["frame"] = {{"frames_per_repeat", std::llround(frames)}, {"p50_ms", frame_p50 * 1e3}, {"p95_ms", frame_p95 * 1e3},
                  {"max_ms", frame_max * 1e3}, {"fps_p50", frame_p50 > 0 ? 1.0 / frame_p50 : 0.0}};
    j["servo_without_rendering"] = idle_j;
    j["servo_with_rendering"] = busy_j;
    j["target"] = {{"frame_p95_ms_limit", kTargetFrameS * 1e3},
                   {"frame_met", frame_p95 <= kTargetFrameS},
                   {"overruns_added", overruns_added},
                   {"servo_met", overruns_added <= 0}};
    out << j.dump(2) << "\n";
    return 0;
  }
  out << "Frame benchmark: scene " << spec.name << ", " << kWidth << "x" << kHeight << ", "
      << (renderer ? renderer : "?") << " (" << (gl_version ? gl_version : "?") << ")\n"
      << "medians of " << repeats << " repeat(s) of " << seconds << " s per phase\n\n"
      << std::fixed << std::setprecision(2) << "frame time p50 " << frame_p50 * 1e3 << " ms, p95 "
      << frame_p95 * 1e3 << " ms, max " << frame_max * 1e3 << " ms (" << std::setprecision(1)
      << (frame_p50 > 0 ? 1.0 / frame_p50 : 0.0) << " fps at p50; target 60 fps: "
      << (frame_p95 <= kTargetFrameS ? "met" : "not met") << ")\n\n";
  for (const auto* pj : {&idle_j, &busy_j}) {
    const nlohmann::json& p = *pj;
    out << (pj == &idle_j ? "servo, UI idle:      " : "servo, UI rendering: ") << std::setprecision(1)
        << "jitter p50 " << p["period_jitter_p50_ns"].get<long long>() / 1e3 << " us, p99 "
        << p["period_jitter_p99_ns"].get<long long>() / 1e3 << " us, max "
        << p["period_jitter_max_ns"].get<long long>() / 1e3 << " us, overruns " << std::setprecision(0)
        << p["overruns"].get<long long>() << " (" << p["overruns_per_repeat"].dump() << ")"
        << (p["sched_fifo"].get<bool>() ? ", SCHED_FIFO" : ", best effort") << "\n";
  }
  out << "overruns added by rendering: " << overruns_added << " (target: none)\n";
  return 0;
}

}  // namespace pliant::bench
