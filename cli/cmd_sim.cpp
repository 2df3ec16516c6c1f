// `flarerig sim render`: render one frame of the physics sim camera to a 16-bit PNG.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "drivers/core/image_io.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig::cli {
namespace {

struct SimRenderArgs {
  std::string out;
  std::uint64_t seed = 1;
  std::uint64_t noise_seed = 0;
  std::string lens = "clean";
  std::vector<double> shift{0, 0};
  double rotate = 0;
  std::string size = "1024x683";
  std::string background;
  int sources = 6;
  double brightness = 1.0;
  bool moving_object = false;
  bool json = false;
  bool no_ghosts = false;
  std::vector<double> ghost_decentre{0, 0};
  double source_flux = 2e4;
  int iso = 400;
  double shutter = 0.25;
  double aperture = 8;
};

Result<cv::Size> parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0;
  if (std::sscanf(s.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w < 64 || h < 64 || w > 20000 ||
      h > 20000)
    return fail(ErrorCode::BadInput, "--size wants WxH between 64 and 20000 px, e.g. 1024x683 (got '" + s + "')");
  return cv::Size(w, h);
}

int run_render(const SimRenderArgs& a) {
  auto size = parse_size(a.size);
  if (!size) return report_error(size.error());
  auto lens = optics::lens_preset(a.lens, a.seed);
  if (!lens) return report_error(lens.error());
  optics::SceneOptions so;
  so.size = *size;
  so.seed = a.seed;
  so.light_sources = a.sources;
  so.brightness = a.brightness;
  so.source_flux = a.source_flux;
  auto world = std::make_shared<optics::SimWorld>();
  if (!a.background.empty()) {
    auto w = optics::world_from_background(a.background, so);
    if (!w) return report_error(w.error());
    *world = std::move(*w);
  } else {
    *world = optics::make_night_scene(so);
  }
  world->lens = *lens;
  world->ghost_centre_offset = {a.ghost_decentre[0], a.ghost_decentre[1]};
  if (a.no_ghosts) world->ghosts.clear();
  sim::SimCameraOptions co;
  co.noise_seed = a.noise_seed ? a.noise_seed : std::hash<std::string>{}(a.out) | 1;
  if (a.shift[0] != 0 || a.shift[1] != 0 || a.rotate != 0 || a.moving_object) {
    if (a.shift[0] != 0 || a.shift[1] != 0 || a.rotate != 0)
      co.faults.push_back({sim::ScheduledFault::Kind::Bump, 1, {a.shift[0], a.shift[1], a.rotate}, 1.0});
    if (a.moving_object) co.faults.push_back({sim::ScheduledFault::Kind::MovingObject, 1, {}, 1.0});
  }
  sim::SimCamera cam(world, co);
  if (auto s = cam.open(); !s) return report_error(s.error());
  ExposureSettings es{a.iso, a.shutter, a.aperture, 35.0, "daylight"};
  if (auto s = cam.lock(es); !s) return report_error(s.error());
  auto frame = cam.capture(a.out);
  if (!frame) return report_error(frame.error());
  if (a.json) {
    nlohmann::json j = {
        {"out", a.out},   {"width", size->width},   {"height", size->height},  {"seed", a.seed},
        {"lens", a.lens}, {"shift", a.shift},       {"rotate_deg", a.rotate},  {"moving_object", a.moving_object},
        {"iso", a.iso},   {"shutter_s", a.shutter}, {"aperture_f", a.aperture}};
    nlohmann::json src = nlohmann::json::array();
    for (const auto& s : world->sources) {
      auto p = optics::apply_pose({a.shift[0], a.shift[1], a.rotate}, {s.x, s.y}, world->centre());
      src.push_back({{"x", p.x}, {"y", p.y}, {"radius", s.radius}, {"flux", {s.flux[0], s.flux[1], s.flux[2]}}});
    }
    j["light_sources"] = src;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("wrote %s (%dx%d, lens %s, %zu light sources)\n", a.out.c_str(), size->width, size->height,
                a.lens.c_str(), world->sources.size());
  }
  return 0;
}

}  // namespace

void add_sim_commands(CLI::App& app, Action& action) {
  auto* sim = app.add_subcommand("sim", "The physics sim camera (the same one tests and --sim use)");
  sim->require_subcommand(1);
  auto args = std::make_shared<SimRenderArgs>();
  auto* r = sim->add_subcommand("render", "Render one night frame through a lens state to a 16-bit PNG");
  r->add_option("--out", args->out, "Output PNG (16-bit, linear)")->required();
  r->add_option("--seed", args->seed, "Scene seed (same seed, same scene)");
  r->add_option("--noise-seed", args->noise_seed,
                "Sensor noise seed (default: derived from --out, so two files differ)");
  std::string lens_help = "Lens state:";
  for (const auto& n : optics::lens_preset_names()) lens_help += " " + n;
  r->add_option("--lens", args->lens, lens_help)->capture_default_str();
  r->add_option("--shift", args->shift,
                "Camera pose in px: DX DY (the distant scene and its sources move by it, the ghosts move against\n"
                "them through the optical centre: render the views of a slider sequence with the same --seed)")
      ->expected(2);
  r->add_option("--ghost-decentre", args->ghost_decentre,
                "The lens's optical centre (the ghosts' centre) minus the frame centre, px: DX DY")
      ->expected(2);
  r->add_flag("--no-ghosts", args->no_ghosts, "Render without reflective ghosts (the ghost-free truth of a view)");
  r->add_option("--source-flux", args->source_flux,
                "Typical total flux of a light source (brighter sources, brighter ghosts)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9));
  r->add_option("--rotate", args->rotate, "Camera bump rotation in degrees");
  r->add_option("--size", args->size, "Frame size WxH")->capture_default_str();
  r->add_option("--background", args->background,
                "Use this image as the scene background instead of the procedural city");
  r->add_option("--sources", args->sources, "Number of light sources")
      ->capture_default_str()
      ->check(CLI::Range(0, 200));
  r->add_option("--brightness", args->brightness, "Background brightness factor (0.05 gives SNR < 5 night frames)");
  r->add_flag("--moving-object", args->moving_object, "Put a car (5% of the frame) into the scene");
  r->add_option("--iso", args->iso, "ISO")->capture_default_str();
  r->add_option("--shutter", args->shutter, "Shutter time, s")->capture_default_str();
  r->add_option("--aperture", args->aperture, "f-number")->capture_default_str();
  r->add_flag("--json", args->json, "Print what was rendered as JSON");
  r->callback([&action, args] { action = [args] { return run_render(*args); }; });
}

}  // namespace flarerig::cli
