#include "v2x_perception/core/track_prediction.hpp"

namespace v2x_perception
{
PredictionObject predictionObjectOf(const Track& t, const ObjectTracker& tracker, const OccupancyPredictor& predictor)
{
  PredictionObject o;
  o.position_covariance_m2 = t.filter.positionCovariance();
  const SteadyVelocity steady = tracker.steadyVelocity(t);
  if (tracker.agrees(t, steady))  // (false if there is no steady window)
  {
    o.velocity_mps = steady.velocity_mps;
    o.velocity_covariance_m2ps2 = steady.covariance_m2ps2;
  }
  else
  {
    o.velocity_mps = t.filter.velocity();
    o.velocity_covariance_m2ps2 = t.filter.velocityCovariance();
    o.position_velocity_covariance_m2ps = t.filter.covariance().topRightCorner<2, 2>();
  }
  const StopAndGoRates sg = tracker.stopAndGoRates(t);
  if (sg.valid)
  {
    // Seen to stop: it may stop (or start) again within the horizon.
    o.stop_rate_hz = sg.stop_rate_hz;
    o.start_rate_hz = sg.start_rate_hz;
    // (Standing since its stop unless it moves now, slower than a restart counts.)
    o.walking_now = !t.standing || predictor.effectiveVelocity(o).squaredNorm() > 0.0;
    o.walk_velocity_mps = o.walking_now ? o.velocity_mps : t.walk_velocity_mps;
  }
  o.cells = t.last_detection.footprint.empty() ? t.last_detection.cells : t.last_detection.footprint;
  o.offset_m = t.filter.position() - t.last_detection.centroid_m;
  return o;
}

std::vector<PredictionObject> predictionObjectsOf(const std::vector<Track>& tracks, const ObjectTracker& tracker,
                                                 const OccupancyPredictor& predictor)
{
  std::vector<PredictionObject> out;
  out.reserve(tracks.size());
  for (const Track& t : tracks)
    out.push_back(predictionObjectOf(t, tracker, predictor));
  return out;
}

}  // namespace v2x_perception
