#pragma once
// Text for XML and HTML content and attribute values (the SVG plots, the report page, the
// calibration report's picture): & < > " ' as entities; control characters that XML 1.0 forbids
// become '?'.
#include <string>
#include <string_view>

namespace btfkit {

std::string xml_escape(std::string_view text);

}  // namespace btfkit
