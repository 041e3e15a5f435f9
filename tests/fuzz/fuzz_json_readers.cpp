// libFuzzer target: every reader of btfkit's JSON, JSON Lines and .lp files, through the same
// entry points the commands use. The first byte chooses the reader; the rest, cut at each NUL,
// are the files of its folder (kReaders below). A reader must return or throw btfkit::Error.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "acquisition/rig_file.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/json_io.hpp"
#include "core/radiometry_model.hpp"
#include "core/session.hpp"
#include "rectify/rectified_set.hpp"
#include "sim/calibration_config.hpp"
#include "sim/calibration_truth.hpp"
#include "sim/sim_config.hpp"
#include "tests/fuzz/fuzz_support.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
namespace fs = std::filesystem;

namespace {

struct Reader {
  const char* name;
  std::vector<const char*> files;  // written from the input's parts, in order, into the scratch folder
  std::function<void(const fs::path& dir)> read;
};

const std::vector<Reader> kReaders = {
    {"read_json_file", {"file.json"}, [](const fs::path& d) { read_json_file(d / "file.json"); }},
    {"load_board", {"board.json"}, [](const fs::path& d) { load_board(d / "board.json"); }},
    {"camera model", {"camera.json"}, [](const fs::path& d) { read_json_file_as<CameraModel>(d / "camera.json"); }},
    {"radiometry model", {"radiometry.json"},
     [](const fs::path& d) { read_json_file_as<RadiometryModel>(d / "radiometry.json"); }},
    {"read_session", {"session.json", "journal.jsonl", "board.json"},
     [](const fs::path& d) { read_session(d, {.check_files = false}); }},
    {"read_rectified_set", {"manifest.json", "records.jsonl"},
     [](const fs::path& d) { rectify::read_rectified_set(d, false); }},
    {"truth::read_ground_truth", {"truth/truth.json", "truth/frames.jsonl"}, [](const fs::path& d) { truth::read_ground_truth(d); }},
    {"read_calibration_truth", {"truth.json", "board.json"}, [](const fs::path& d) { sim::read_calibration_truth(d); }},
    {"read_rig_file", {"rig.json", "camera.json", "board.json", "lights.lp"},
     [](const fs::path& d) { acquisition::read_rig_file(d / "rig.json"); }},
    {"read_lp_file", {"lights.lp"}, [](const fs::path& d) { acquisition::read_lp_file(d / "lights.lp", 500); }},
    {"read_lights_file", {"lights.json"}, [](const fs::path& d) { acquisition::read_lights_file(d / "lights.json", 500); }},
    {"sim config", {"sim.json"},
     [](const fs::path& d) {
       sim::SimConfig c;
       sim::update_from_json(c, read_json_file(d / "sim.json"));
     }},
    {"calibration capture config", {"calibration.json"},
     [](const fs::path& d) {
       sim::CalibrationCaptureConfig c;
       sim::update_from_json(c, read_json_file(d / "calibration.json"));
     }},
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const Reader& reader = kReaders[data[0] % kReaders.size()];
  const auto parts = fuzz::split_parts({reinterpret_cast<const char*>(data) + 1, size - 1});
  fuzz::clear_scratch();
  for (size_t i = 0; i < reader.files.size() && i < parts.size(); ++i) fuzz::write_scratch(reader.files[i], parts[i]);
  fuzz::expect_clean(reader.name, [&] { reader.read(fuzz::scratch_dir()); });
  return 0;
}
