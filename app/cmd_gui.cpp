// `weft gui [--headless --script UI.json --screenshot P.png --size WxH]`: the desktop UI
// (app/gui/). With a display it opens a GLFW window; --headless draws the same UI into an OSMesa
// framebuffer (no display needed) for scripted sessions, tests and screenshots.
#include <cmath>

#include "commands.hpp"
#include "weft/errors.hpp"

#ifdef WEFT_HAS_GUI
#include "gui/gui_app.hpp"
#endif

namespace weft::app {

void addGuiCommand(CLI::App& app, CommandRunner& run) {
#ifdef WEFT_HAS_GUI
  struct GuiCli {
    gui::GuiArgs args;
    std::string size = "1600x1000";
  };
  auto c = std::make_shared<GuiCli>();
  auto* sub = app.add_subcommand("gui", "The desktop UI (a window when a display exists; --headless renders off-screen)");
  sub->add_flag("--headless", c->args.headless, "Draw the UI off-screen through OSMesa (no display needed)");
  sub->add_option("--script", c->args.script,
                  "UI.json: {\"actions\": [...]} with load, load_design, output, set, click, wait, screenshot, flip_crossing, click_view, dump_state");
  sub->add_option("--screenshot", c->args.screenshot, "Write a PNG of the UI after the script (or the first frames)");
  sub->add_option("--size", c->size, "Window / framebuffer size WIDTHxHEIGHT in pixels")->capture_default_str();
  sub->callback([c, &run] {
    run = [c] {
      double w = 0, h = 0;
      parseSize2("--size", c->size, w, h);
      if (w != std::floor(w) || h != std::floor(h) || w < 640 || h < 400 || w > 8192 || h > 8192)
        throw InputError("--size: expected whole pixel sizes from 640x400 to 8192x8192, got '" + c->size + "'");
      c->args.width = static_cast<int>(w);
      c->args.height = static_cast<int>(h);
      return gui::runGui(c->args);
    };
  });
#else
  (void)app;
  (void)run;
#endif
}

}  // namespace weft::app
