#pragma once
// The view directions a model is built on, from a rectified set. The model's grid has one
// direction per view (a view is one camera placement: all its photos, one per light, share it),
// so each view's direction is the normalised mean of the measured directions of its accepted
// photos; the spread of those photos about the mean says how steady the camera was (and how
// precise the measurement is). Nominal: the session's direction for the view, as before pose
// measurement existed.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rectify/rectified_set.hpp"

namespace btfkit::rectify {

enum class DirectionSource { Measured, Nominal };
// "measured" or "nominal"; throws btfkit::Error otherwise.
DirectionSource parse_direction_source(const std::string& name);
const char* direction_source_name(DirectionSource s);

struct ViewDirectionEstimate {
  int view = 0;
  int images = 0;    // accepted, lit images of the view (0: all rejected, dir is the nominal one;
                     // no record at all: dir is zero)
  int measured = 0;  // of them with a measured pose
  Eigen::Vector3d dir = Eigen::Vector3d::Zero();      // what the model uses
  Eigen::Vector3d nominal = Eigen::Vector3d::Zero();  // the session's (normalised mean over the images)
  double spread_deg = 0;        // max angle of a measured image direction from the measured mean
  double from_nominal_deg = 0;  // angle between the measured mean and the nominal direction
  bool fell_back = false;       // Measured asked, but no image of the view had a pose: nominal used
};

struct ModelViewDirections {
  DirectionSource source = DirectionSource::Measured;
  std::vector<ViewDirectionEstimate> views;  // indexed by view
  long images = 0;          // accepted, lit images with a view
  long without_pose = 0;    // of them without a measured pose
  long views_fell_back = 0; // views whose direction is the nominal one although Measured was asked
  double max_spread_deg = 0;
};

// Over the accepted records with a view and a nominal direction, dark frames (light < 0)
// excluded, as the model excludes them (a view whose images were all rejected gets the nominal
// direction of its rejected records: the model fills its texels). With Measured, a view with no measured image uses its
// nominal direction (counted in views_fell_back); the measured mean and spread are reported with
// either source.
ModelViewDirections model_view_directions(const std::vector<RectifiedRecord>& records, DirectionSource source);

}  // namespace btfkit::rectify
