#include "core/board.hpp"

#include <cmath>
#include <set>

#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit {

const BoardTag* Board::find_tag(int id) const {
  for (const auto& t : tags)
    if (t.id == id) return &t;
  return nullptr;
}

static double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

void Board::validate() const {
  if (chessboard) {
    const Chessboard& c = *chessboard;
    if (!tags.empty()) throw Error("board: has both tags and a chessboard (a board file describes one target)");
    if (c.columns < 2 || c.rows < 2 || c.columns > 1000 || c.rows > 1000)
      throw Error("board: chessboard needs 2..1000 inner corners per row and column (got " +
                  std::to_string(c.columns) + " x " + std::to_string(c.rows) + ")");
    if (!(std::isfinite(c.square_mm) && c.square_mm > 0)) throw Error("board: chessboard square_mm must be positive");
    return;
  }
  if (family.empty()) throw Error("board: empty tag family");
  if (!(std::isfinite(sample.x0) && std::isfinite(sample.x1) && std::isfinite(sample.y0) &&
        std::isfinite(sample.y1)) ||
      !(sample.x0 < sample.x1 && sample.y0 < sample.y1))
    throw Error("board: sample rectangle must have x0 < x1 and y0 < y1");
  if (tags.empty()) throw Error("board: has neither tags nor a chessboard");
  std::set<int> ids;
  for (size_t i = 0; i < tags.size(); ++i) {
    const BoardTag& t = tags[i];
    std::string where = "board: tags[" + std::to_string(i) + "] (id " + std::to_string(t.id) + ")";
    if (t.id < 0) throw Error(where + ": negative id");
    if (!ids.insert(t.id).second) throw Error(where + ": duplicate id");
    for (const auto& c : t.corners_mm)
      if (!c.allFinite()) throw Error(where + ": corner is not finite");
    for (int k = 0; k < 4; ++k) {
      Eigen::Vector2d e0 = t.corners_mm[(k + 1) % 4] - t.corners_mm[k];
      Eigen::Vector2d e1 = t.corners_mm[(k + 2) % 4] - t.corners_mm[(k + 1) % 4];
      if (cross2(e0, e1) <= 1e-9)
        throw Error(where +
                    ": corners are not a counter-clockwise convex quad (apriltag order: "
                    "(-1,1), (1,1), (1,-1), (-1,-1) in tag coordinates)");
    }
    Eigen::Vector2d lo = t.corners_mm[0], hi = t.corners_mm[0];
    for (const auto& c : t.corners_mm) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
    if (lo.x() < sample.x1 && hi.x() > sample.x0 && lo.y() < sample.y1 && hi.y() > sample.y0)
      throw Error(where + ": overlaps the sample rectangle");
  }
}

Board make_ring_board(const BoardLayoutOptions& o) {
  if (!(o.sample_width_mm > 0 && o.sample_height_mm > 0 && o.tag_size_mm > 0 && o.gap_mm >= 0 &&
        o.min_pitch_mm >= o.tag_size_mm))
    throw Error("board layout: sizes must be positive and min_pitch_mm >= tag_size_mm");
  Board b;
  b.family = o.family;
  b.sample = {-o.sample_width_mm / 2, -o.sample_height_mm / 2, o.sample_width_mm / 2,
              o.sample_height_mm / 2};
  const double s = o.tag_size_mm;
  // Tag centres lie on a rectangle around the window; corner tags included.
  const double cx = o.sample_width_mm / 2 + o.gap_mm + s / 2;
  const double cy = o.sample_height_mm / 2 + o.gap_mm + s / 2;
  const int nx = std::max(2, 1 + int(std::floor(2 * cx / o.min_pitch_mm)));
  const int ny = std::max(2, 1 + int(std::floor(2 * cy / o.min_pitch_mm)));
  std::vector<Eigen::Vector2d> centres;
  for (int i = 0; i < nx - 1; ++i) centres.emplace_back(-cx + 2 * cx * i / (nx - 1), -cy);
  for (int j = 0; j < ny - 1; ++j) centres.emplace_back(cx, -cy + 2 * cy * j / (ny - 1));
  for (int i = 0; i < nx - 1; ++i) centres.emplace_back(cx - 2 * cx * i / (nx - 1), cy);
  for (int j = 0; j < ny - 1; ++j) centres.emplace_back(-cx, cy - 2 * cy * j / (ny - 1));
  int id = o.first_id;
  for (const auto& c : centres) {
    BoardTag t;
    t.id = id++;
    t.corners_mm = {Eigen::Vector2d(c.x() - s / 2, c.y() - s / 2),
                    Eigen::Vector2d(c.x() + s / 2, c.y() - s / 2),
                    Eigen::Vector2d(c.x() + s / 2, c.y() + s / 2),
                    Eigen::Vector2d(c.x() - s / 2, c.y() + s / 2)};
    b.tags.push_back(t);
  }
  b.validate();
  return b;
}

void to_json(nlohmann::json& j, const Board& b) {
  if (b.chessboard) {
    j = nlohmann::json{{"format", "btfkit-board"}, {"version", 1}, {"units", "mm"},
                       {"chessboard", {{"columns", b.chessboard->columns}, {"rows", b.chessboard->rows},
                                       {"square_mm", b.chessboard->square_mm}}}};
    return;
  }
  j = nlohmann::json{{"format", "btfkit-board"},
                     {"version", 1},
                     {"units", "mm"},
                     {"family", b.family},
                     {"sample", {{"x0", b.sample.x0}, {"y0", b.sample.y0},
                                 {"x1", b.sample.x1}, {"y1", b.sample.y1}}}};
  auto& tags = j["tags"] = nlohmann::json::array();
  for (const auto& t : b.tags) {
    nlohmann::json corners = nlohmann::json::array();
    for (const auto& c : t.corners_mm) corners.push_back({c.x(), c.y()});
    tags.push_back({{"id", t.id}, {"corners", corners}});
  }
}

void from_json(const nlohmann::json& j, Board& b) {
  const std::string ctx = "board";
  if (json_field_or<std::string>(j, "format", "btfkit-board", ctx) != "btfkit-board")
    throw Error("board: 'format' is not \"btfkit-board\"");
  int version = json_field_or<int>(j, "version", 1, ctx);
  if (version != 1) throw Error("board: unsupported version " + std::to_string(version));
  b = Board{};
  const bool has_tags = j.contains("tags"), has_chessboard = j.contains("chessboard");
  if (has_tags && has_chessboard)
    throw Error("board: has both 'tags' and 'chessboard' (a board file describes one target)");
  if (!has_tags && !has_chessboard) throw Error("board: has neither 'tags' nor 'chessboard'");
  if (has_chessboard) {
    const auto c = json_field<nlohmann::json>(j, "chessboard", ctx);
    check_known_fields(c, {"columns", "rows", "square_mm"}, "board: chessboard");
    b.chessboard = Chessboard{json_field<int>(c, "columns", "board: chessboard"),
                              json_field<int>(c, "rows", "board: chessboard"),
                              json_field<double>(c, "square_mm", "board: chessboard")};
    b.validate();
    return;
  }
  b.family = json_field<std::string>(j, "family", ctx);
  const auto s = json_field<nlohmann::json>(j, "sample", ctx);
  b.sample = {json_field<double>(s, "x0", "board: sample"), json_field<double>(s, "y0", "board: sample"),
              json_field<double>(s, "x1", "board: sample"), json_field<double>(s, "y1", "board: sample")};
  auto tags = json_field<nlohmann::json>(j, "tags", ctx);
  if (!tags.is_array()) throw Error("board: 'tags' must be an array");
  for (size_t i = 0; i < tags.size(); ++i) {
    std::string where = "board: tags[" + std::to_string(i) + "]";
    BoardTag t;
    t.id = int(json_whole_field(tags[i], "id", 1u << 20, where));  // no family has a million codes
    auto corners = json_field<std::vector<std::array<double, 2>>>(tags[i], "corners", where);
    if (corners.size() != 4) throw Error(where + ": 'corners' must hold 4 points");
    for (int k = 0; k < 4; ++k) t.corners_mm[k] = {corners[k][0], corners[k][1]};
    b.tags.push_back(t);
  }
  b.validate();
}

Board load_board(const std::filesystem::path& path) { return read_json_file_as<Board>(path); }

void save_board(const Board& board, const std::filesystem::path& path) {
  board.validate();
  write_json_file(path, nlohmann::json(board));
}

}  // namespace btfkit
