#pragma once
// The AprilTag families btfkit reads (rectify/tag_detector) and draws (sim/tag_family): one table
// of the apriltag library's own constructors, by the library's names ("tag36h11", ...).
#include <memory>
#include <string>
#include <vector>

struct apriltag_family;  // <apriltag.h>'s apriltag_family_t

namespace btfkit {

using TagFamilyPtr = std::unique_ptr<apriltag_family, void (*)(apriltag_family*)>;

// The family called `name`, made by the library (and destroyed by it). Throws btfkit::Error
// "unknown tag family '<name>' (known: ...)" for a name not in the table.
TagFamilyPtr create_tag_family(const std::string& name);

// The names of the table, in its order (tag36h11 first).
std::vector<std::string> tag_family_names();

}  // namespace btfkit
