#include "v2x_perception/core/v2x_object_fusion.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <tuple>

// Eigen
#include <Eigen/Dense>

// v2x_perception
#include "v2x_perception/core/association.hpp"

namespace v2x_perception
{
std::string V2XObjectFusionParams::validate() const
{
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(max_age_s))
    return "max_age_s must be > 0";
  if (!positive(gate_chi2))
    return "gate_chi2 must be > 0";
  if (!(acceleration_psd_m2ps3 >= 0.0 && std::isfinite(acceleration_psd_m2ps3)))
    return "acceleration_psd_m2ps3 must be >= 0";
  if (!(association_std_m >= 0.0 && std::isfinite(association_std_m)))
    return "association_std_m must be >= 0";
  if (!positive(min_position_std_m))
    return "min_position_std_m must be > 0";
  for (double v : { pedestrian_size_m, bicycle_length_m, bicycle_width_m, vehicle_length_m, vehicle_width_m,
                    unknown_size_m })
    if (!positive(v))
      return "class sizes must be > 0";
  if (!(footprint_probability > 0.0 && footprint_probability <= 1.0))
    return "footprint_probability must be in (0, 1]";
  return "";
}

V2XObjectFusion::V2XObjectFusion(const V2XObjectFusionParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("V2XObjectFusion: " + err);
}

void V2XObjectFusion::setParams(const V2XObjectFusionParams& params)
{
  const std::string err = params.validate();
  if (!err.empty())
    throw std::invalid_argument("V2XObjectFusion: " + err);
  params_ = params;
}

void V2XObjectFusion::reset()
{
  reports_.clear();
  v2x_ids_.clear();
}

bool V2XObjectFusion::isEcho(const V2XObjectInput& r) const
{
  if (params_.own_station_id == 0 || r.source_ids.empty())
    return false;
  const std::string own = std::to_string(params_.own_station_id) + ":";
  return std::all_of(r.source_ids.begin(), r.source_ids.end(),
                     [&](const std::string& id) { return id.compare(0, own.size(), own) == 0; });
}

size_t V2XObjectFusion::addReports(const std::vector<V2XObjectInput>& reports)
{
  size_t news = 0;
  for (const V2XObjectInput& r : reports)
  {
    if (isEcho(r))
      continue;
    auto it = reports_.find(r.key);
    if (it == reports_.end())
    {
      reports_.emplace(r.key, r);
      ++news;
    }
    else if (r.measurement_time_s >= it->second.measurement_time_s)
    {
      news += r.measurement_time_s > it->second.measurement_time_s;
      it->second = r;
    }
  }
  return news;
}

Eigen::Vector2d V2XObjectFusion::footprintSize(const V2XObjectInput& r) const
{
  Eigen::Vector2d prior;
  switch (r.classification)
  {
    case ObjectClass::kPedestrian:
      prior = { params_.pedestrian_size_m, params_.pedestrian_size_m };
      break;
    case ObjectClass::kBicycle:
      prior = { params_.bicycle_length_m, params_.bicycle_width_m };
      break;
    case ObjectClass::kVehicle:
      prior = { params_.vehicle_length_m, params_.vehicle_width_m };
      break;
    default:
      prior = { params_.unknown_size_m, params_.unknown_size_m };
  }
  // A reported size replaces the prior axis by axis (0 or non-finite = not reported).
  return { r.length_m > 0.0 && std::isfinite(r.length_m) ? r.length_m : prior.x(),
           r.width_m > 0.0 && std::isfinite(r.width_m) ? r.width_m : prior.y() };
}

std::vector<FootprintCell> V2XObjectFusion::footprintCells(const GridGeometry& g, const Eigen::Vector2d& c,
                                                           double length_m, double width_m, double yaw_rad,
                                                           bool elliptic, float p)
{
  const double hl = 0.5 * length_m, hw = 0.5 * width_m;
  const double cs = std::cos(yaw_rad), sn = std::sin(yaw_rad);
  const double ex = std::abs(cs) * hl + std::abs(sn) * hw, ey = std::abs(sn) * hl + std::abs(cs) * hw;
  const CellIndex lo = g.cellOf(c.x() - ex, c.y() - ey), hi = g.cellOf(c.x() + ex, c.y() + ey);
  std::vector<FootprintCell> cells;
  for (int y = lo.y; y <= hi.y; ++y)
    for (int x = lo.x; x <= hi.x; ++x)
    {
      const double dx = g.centreX(x) - c.x(), dy = g.centreY(y) - c.y();
      const double u = (cs * dx + sn * dy) / hl, v = (-sn * dx + cs * dy) / hw;
      if (elliptic ? u * u + v * v <= 1.0 : (std::abs(u) <= 1.0 && std::abs(v) <= 1.0))
        cells.push_back({ x, y, p });
    }
  if (cells.empty())
  {
    const CellIndex k = g.cellOf(c.x(), c.y());
    cells.push_back({ k.x, k.y, p });
  }
  return cells;
}

void V2XObjectFusion::covarianceIntersection(const Eigen::Vector2d& a, const Eigen::Matrix2d& A,
                                             const Eigen::Vector2d& b, const Eigen::Matrix2d& B,
                                             Eigen::Vector2d& fused, Eigen::Matrix2d& fused_cov)
{
  const Eigen::Matrix2d Ai = A.inverse(), Bi = B.inverse();
  // det(Bi + w D) = det Bi + w tr(adj(Bi) D) + w^2 det D: a quadratic in w, maximised on [0, 1].
  const Eigen::Matrix2d D = Ai - Bi;
  Eigen::Matrix2d adj;
  adj << Bi(1, 1), -Bi(0, 1), -Bi(1, 0), Bi(0, 0);
  const double c0 = Bi.determinant(), c1 = (adj * D).trace(), c2 = D.determinant();
  auto f = [&](double w) { return c0 + w * c1 + w * w * c2; };
  // Candidates, the middle first: equally informative estimates get equal weights.
  double w = 0.5;
  const double tol = 1e-12 * std::abs(c0);
  for (double c : { 0.0, 1.0, c2 < 0.0 ? std::clamp(-c1 / (2.0 * c2), 0.0, 1.0) : 0.5 })
    if (f(c) > f(w) + tol)
      w = c;
  const Eigen::Matrix2d info = w * Ai + (1.0 - w) * Bi;
  fused_cov = info.inverse();
  fused = fused_cov * (w * Ai * a + (1.0 - w) * Bi * b);
}

std::vector<FusedObject> V2XObjectFusion::fuse(double stamp_s, const GridGeometry& geometry,
                                               const std::vector<Track>& lidar_tracks,
                                               const std::vector<PredictionObject>& lidar_objects)
{
  if (lidar_objects.size() != lidar_tracks.size())
    throw std::invalid_argument("V2XObjectFusion::fuse: one PredictionObject per track expected");
  // Reports at the grid stamp; too old (or too far ahead) ones are dropped for good.
  struct Moved
  {
    const V2XObjectInput* report;
    Eigen::Vector2d position;
    Eigen::Matrix2d covariance;
  };
  std::vector<Moved> moved;
  const double floor_var = params_.min_position_std_m * params_.min_position_std_m;
  for (auto it = reports_.begin(); it != reports_.end();)
  {
    const V2XObjectInput& r = it->second;
    const double dt = stamp_s - r.measurement_time_s;
    if (std::abs(dt) > params_.max_age_s)
    {
      it = reports_.erase(it);
      continue;
    }
    Eigen::Matrix2d cov = r.position_covariance_m2 + dt * dt * r.velocity_covariance_m2ps2 +
                          params_.acceleration_psd_m2ps3 * std::abs(dt * dt * dt) / 3.0 * Eigen::Matrix2d::Identity();
    cov = 0.5 * (cov + cov.transpose());
    cov.diagonal() = cov.diagonal().cwiseMax(floor_var);
    moved.push_back({ &r, r.position_m + r.velocity_mps * dt, cov });
    ++it;
  }

  // Global nearest neighbour, as the tracker associates its detections.
  std::vector<CandidatePair> pairs;
  for (size_t i = 0; i < lidar_tracks.size(); ++i)
    for (size_t j = 0; j < moved.size(); ++j)
    {
      const Eigen::Vector2d d = moved[j].position - lidar_tracks[i].filter.position();
      const Eigen::Matrix2d S = moved[j].covariance + lidar_objects[i].position_covariance_m2 +
                                2.0 * params_.association_std_m * params_.association_std_m * Eigen::Matrix2d::Identity();
      const double d2 = d.dot(S.ldlt().solve(d));
      if (d2 <= params_.gate_chi2)
        pairs.emplace_back(d2, i, j);
    }
  const std::vector<int> match_of_track = greedyAssign(pairs, lidar_tracks.size(), moved.size());
  std::vector<char> report_used(moved.size(), 0);
  for (int j : match_of_track)
    if (j >= 0)
      report_used[j] = 1;

  // Reports in the gate of a track that another report matched: absorbed into that track.
  std::vector<std::vector<size_t>> absorbed(lidar_tracks.size());
  for (const auto& [d2, i, j] : pairs)
  {
    (void)d2;
    if (report_used[j] || match_of_track[i] < 0)
      continue;
    absorbed[i].push_back(j);
    report_used[j] = 1;
  }
  auto sourceIds = [](const V2XObjectInput& r) {
    return r.source_ids.empty() ? std::vector<std::string>{ r.key } : r.source_ids;
  };
  // What a V2X report says of an object beyond its state: class, sources, footprint size.
  auto describe = [&](FusedObject& o, const V2XObjectInput& r) {
    o.classification = r.classification;
    o.v2x_source_ids = sourceIds(r);
    const Eigen::Vector2d size = footprintSize(r);
    o.length_m = size.x();
    o.width_m = size.y();
    o.yaw_rad = r.yaw_rad;
  };
  std::vector<FusedObject> out;
  out.reserve(lidar_tracks.size() + moved.size());
  for (size_t i = 0; i < lidar_tracks.size(); ++i)
  {
    const Track& t = lidar_tracks[i];
    FusedObject o;
    o.id = t.id;
    o.source = kSourceLidar;
    o.state = t.state;
    o.lidar_index = static_cast<int>(i);
    o.prediction = lidar_objects[i];
    o.position_m = t.filter.position();
    if (match_of_track[i] >= 0)
    {
      const Moved& m = moved[match_of_track[i]];
      const V2XObjectInput& r = *m.report;
      o.source |= kSourceV2X;
      // Seen by both: confirmed, whatever the lidar's own count says.
      if (o.state == TrackState::kTentative)
        o.state = TrackState::kConfirmed;
      describe(o, r);
      Eigen::Vector2d p, v;
      Eigen::Matrix2d P, V;
      covarianceIntersection(o.position_m, o.prediction.position_covariance_m2, m.position, m.covariance, p, P);
      covarianceIntersection(t.filter.velocity(), o.prediction.velocity_covariance_m2ps2, r.velocity_mps,
                             r.velocity_covariance_m2ps2, v, V);
      o.prediction.offset_m += p - o.position_m;  // the lidar footprint, moved to the fused centre
      o.prediction.position_covariance_m2 = P;
      o.prediction.velocity_mps = v;
      o.prediction.velocity_covariance_m2ps2 = V;
      // The lidar's cross term belongs to its own covariances; with CI's it could make the
      // predicted spread indefinite.
      o.prediction.position_velocity_covariance_m2ps.setZero();
      o.position_m = p;
      for (size_t j : absorbed[i])
        for (const std::string& id : sourceIds(*moved[j].report))
          if (std::find(o.v2x_source_ids.begin(), o.v2x_source_ids.end(), id) == o.v2x_source_ids.end())
            o.v2x_source_ids.push_back(id);
    }
    out.push_back(std::move(o));
  }

  std::set<std::string> live;
  for (size_t j = 0; j < moved.size(); ++j)
  {
    const V2XObjectInput& r = *moved[j].report;
    live.insert(r.key);
    if (report_used[j])
      continue;
    FusedObject o;
    auto id = v2x_ids_.find(r.key);
    if (id == v2x_ids_.end())
    {
      id = v2x_ids_.emplace(r.key, next_v2x_id_).first;
      next_v2x_id_ = next_v2x_id_ == 0xFFFFFFFFu ? 0x80000000u : next_v2x_id_ + 1;
    }
    o.id = id->second;
    o.source = kSourceV2X;
    o.state = TrackState::kConfirmed;
    describe(o, r);
    o.position_m = moved[j].position;
    const float p = static_cast<float>(params_.footprint_probability * std::clamp(r.existence, 0.0, 1.0));
    o.prediction.cells = footprintCells(geometry, o.position_m, o.length_m, o.width_m, r.yaw_rad,
                                        r.classification != ObjectClass::kVehicle, p);
    // The cells sit on the grid; the offset puts their centre exactly on the reported position.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const FootprintCell& c : o.prediction.cells)
      mean += Eigen::Vector2d(geometry.centreX(c.x), geometry.centreY(c.y));
    mean /= static_cast<double>(o.prediction.cells.size());
    o.prediction.offset_m = o.position_m - mean;
    o.prediction.velocity_mps = r.velocity_mps;
    o.prediction.position_covariance_m2 = moved[j].covariance;
    o.prediction.velocity_covariance_m2ps2 = r.velocity_covariance_m2ps2;
    out.push_back(std::move(o));
  }
  for (auto it = v2x_ids_.begin(); it != v2x_ids_.end();)
    it = live.count(it->first) ? std::next(it) : v2x_ids_.erase(it);
  return out;
}

}  // namespace v2x_perception
