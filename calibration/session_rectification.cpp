#include "calibration/session_rectification.hpp"

namespace btfkit::calibration {

std::unique_ptr<SessionRectification> prepare_session_rectification(const std::filesystem::path& dir,
                                                                    const SessionRectificationOptions& o) {
  auto job = std::make_unique<SessionRectification>();
  job->session = read_session(dir);
  const Session& s = job->session;
  rectify::RectifiedSetHeader& h = job->header;
  h.source_kind = "session";
  h.source = dir.string();
  h.board = o.board ? *o.board : s.board;
  h.cameras = rectify::session_camera_models(s.header, o.camera);
  h.camera_source = o.camera ? "file" : "session";
  h.texture = {h.board.sample, o.texels_per_mm};
  if (o.camera) h.options["camera_file"] = o.camera_file;
  job->prepared = session_inputs(s, o.merge);
  job->inputs = std::move(job->prepared.inputs);
  h.units = job->prepared.units;
  h.radiometry = job->prepared.radiometry;
  if (s.has_ground_truth) job->truth = truth::read_ground_truth(dir);
  return job;
}

}  // namespace btfkit::calibration
