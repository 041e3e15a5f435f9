#pragma once
// The fiducial board: AprilTags around the flat sample, in the sample frame (mm). This is the
// description shared by the simulator (which renders it) and rectify/ (which detects it); the file
// format is in docs/formats.md.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

namespace btfkit {

struct RectMm {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // x0 < x1, y0 < y1
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  bool contains(double x, double y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

struct BoardTag {
  int id = 0;
  // The four outer corners of the tag's black border, in the order the apriltag library reports
  // them (detection.p[0..3]: tag coordinates (-1,1), (1,1), (1,-1), (-1,-1)). For a tag printed
  // upright in the sample frame that is (xmin,ymin), (xmax,ymin), (xmax,ymax), (xmin,ymax):
  // counter-clockwise seen from above.
  std::array<Eigen::Vector2d, 4> corners_mm;
};

// A chessboard calibration target, OpenCV's convention: `columns` x `rows` INNER corners (where
// four squares meet). Inner corner (i, j), i < columns along a row, j < rows, lies at
// (i * square_mm, j * square_mm) in the board's frame (right-handed, z out of the printed side).
// Which physical corner is (0, 0) is fixed by OpenCV's detector for asymmetric patterns (one count
// odd, one even): calibration/chessboard_corners.hpp, docs/formats.md.
struct Chessboard {
  int columns = 0, rows = 0;
  double square_mm = 0;
  Eigen::Vector2d corner_mm(int i, int j) const { return {i * square_mm, j * square_mm}; }
};

struct Board {
  std::string family = "tag36h11";
  RectMm sample;  // the sample's rectangle: what rectification maps to the texture
  std::vector<BoardTag> tags;
  // Set for a chessboard target (calibration only: no tags, no sample window; `sample` is unused).
  std::optional<Chessboard> chessboard;

  bool is_chessboard() const { return chessboard.has_value(); }
  const BoardTag* find_tag(int id) const;
  // Throws btfkit::Error naming the first problem: empty family, bad sample rectangle, duplicate
  // or negative id, non-finite corner, a tag that is not a counter-clockwise convex quad, a tag
  // that overlaps the sample rectangle; for a chessboard, fewer than 2 x 2 inner corners or a
  // square that is not positive.
  void validate() const;
};

struct BoardLayoutOptions {
  std::string family = "tag36h11";
  double sample_width_mm = 40;   // the sample window
  double sample_height_mm = 40;
  double tag_size_mm = 10;       // side of the tag's black border square
  double gap_mm = 3;             // from the sample window to the tags' black border
  double min_pitch_mm = 14;      // at least this far between neighbouring tag centres
  int first_id = 0;
};

// A ring of upright tags around a centred sample window; ids counter-clockwise from the lower
// left corner.
Board make_ring_board(const BoardLayoutOptions& options);

void to_json(nlohmann::json& j, const Board& b);
void from_json(const nlohmann::json& j, Board& b);  // validates
// Read and validate a board file; errors name the file (and line, for JSON syntax errors).
Board load_board(const std::filesystem::path& path);
void save_board(const Board& board, const std::filesystem::path& path);

}  // namespace btfkit
