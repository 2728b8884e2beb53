#include "v2x_perception/ros_interface/input_diagnostics.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace v2x_perception
{
namespace
{
// Histogram bin of a duration: log-spaced from 1 us, 2 % wide (so a percentile is within 2 %).
constexpr double kBinBase_s = 1e-6, kBinGrowth = 1.02;

int binOf(double seconds, int bins)
{
  if (!(seconds > kBinBase_s))
    return 0;
  return std::min(bins - 1, static_cast<int>(std::log(seconds / kBinBase_s) / std::log(kBinGrowth)) + 1);
}

double binUpper(int bin)
{
  return kBinBase_s * std::pow(kBinGrowth, bin);
}

double percentile(std::vector<double> v, double q)
{
  if (v.empty())
    return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0.0 ? 1 : 0));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}
}  // namespace

InputDiagnostics::InputDiagnostics(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& input,
                                   const Thresholds& d)
  : input_(input), updater_(nh, pnh, pnh.getNamespace())
{
  limits_.expected_rate_hz = pnh.param("diagnostic_expected_rate_hz", d.expected_rate_hz);
  limits_.rate_tolerance = pnh.param("diagnostic_rate_tolerance", d.rate_tolerance);
  limits_.max_drop_fraction = pnh.param("diagnostic_max_drop_fraction", d.max_drop_fraction);
  limits_.max_processing_ms = pnh.param("diagnostic_max_processing_ms", d.max_processing_ms);
  limits_.no_input_error_s = pnh.param("diagnostic_no_input_error_s", d.no_input_error_s);
  if (!(limits_.expected_rate_hz >= 0.0) || !(limits_.rate_tolerance >= 0.0 && limits_.rate_tolerance <= 1.0) ||
      !(limits_.max_drop_fraction >= 0.0 && limits_.max_drop_fraction <= 1.0) || !(limits_.max_processing_ms > 0.0) ||
      !(limits_.no_input_error_s >= 0.0))
    throw std::invalid_argument(pnh.getNamespace() + ": diagnostic_* thresholds out of range (rates >= 0, "
                                "tolerance and drop fraction in [0, 1], processing time > 0)");
  updater_.setHardwareID("none");
  updater_.add(input + " input", this, &InputDiagnostics::report);
  started_ = window_start_ = ros::Time::now();
  // The updater publishes at most every ~diagnostic_period (ROS time, 1 s by default).
  timer_ = nh.createTimer(ros::Duration(0.1), [this](const ros::TimerEvent&) { updater_.update(); });
}

void InputDiagnostics::received()
{
  std::lock_guard<std::mutex> lock(mutex_);
  ++window_.received;
  last_input_ = ros::Time::now();
}

void InputDiagnostics::droppedForTf()
{
  std::lock_guard<std::mutex> lock(mutex_);
  ++window_.dropped_for_tf;
}

void InputDiagnostics::rejected(const std::string& reason)
{
  std::lock_guard<std::mutex> lock(mutex_);
  ++window_.rejected;
  ++rejected_reasons_[reason.substr(0, 80)];
  if (rejected_reasons_.size() > 20)  // bounded: a flood of distinct messages must not grow it
    rejected_reasons_.erase(rejected_reasons_.begin());
}

void InputDiagnostics::processed(double wall_seconds)
{
  std::lock_guard<std::mutex> lock(mutex_);
  ++window_.processed;
  if (period_times_s_.size() < 100000)  // bounded, whatever the rate
    period_times_s_.push_back(wall_seconds);
  ++total_histogram_[binOf(wall_seconds, kBins)];
  total_max_s_ = std::max(total_max_s_, wall_seconds);
}

void InputDiagnostics::published(size_t outputs)
{
  std::lock_guard<std::mutex> lock(mutex_);
  window_.published += outputs;
}

void InputDiagnostics::report(diagnostic_updater::DiagnosticStatusWrapper& status)
{
  std::lock_guard<std::mutex> lock(mutex_);
  const ros::Time now = ros::Time::now();
  if (now < window_start_)  // the clock went back (bag loop): start over
    window_start_ = started_ = now;
  const double span_s = (now - window_start_).toSec();
  const Window w = window_;
  const double p50_ms = 1e3 * percentile(period_times_s_, 0.5), p99_ms = 1e3 * percentile(period_times_s_, 0.99);
  double period_mean_ms = 0.0, period_max_ms = 0.0;
  for (double t : period_times_s_)
  {
    period_mean_ms += 1e3 * t / period_times_s_.size();
    period_max_ms = std::max(period_max_ms, 1e3 * t);
  }
  period_times_s_.clear();
  // Percentiles of the run from the histogram: the upper edge of the bin that holds the rank.
  auto total_percentile_ms = [this](double q) {
    size_t n = 0;
    for (size_t c : total_histogram_)
      n += c;
    if (n == 0)
      return 0.0;
    const size_t rank = static_cast<size_t>(std::ceil(q * n));
    size_t seen = 0;
    for (int b = 0; b < kBins; ++b)
      if ((seen += total_histogram_[b]) >= rank)
        return 1e3 * std::min(binUpper(b), total_max_s_);
    return 1e3 * total_max_s_;
  };
  total_.received += w.received;
  total_.processed += w.processed;
  total_.dropped_for_tf += w.dropped_for_tf;
  total_.rejected += w.rejected;
  total_.published += w.published;
  window_ = Window();
  window_start_ = now;

  const double rate_hz = span_s > 0.0 ? w.received / span_s : 0.0;
  const double drop_fraction = w.received ? double(w.dropped_for_tf + w.rejected) / w.received : 0.0;
  const double mean_ms = period_mean_ms, max_ms = period_max_ms;
  const double silent_s = (now - (last_input_.isZero() ? started_ : last_input_)).toSec();

  std::ostringstream problems;
  int level = diagnostic_msgs::DiagnosticStatus::OK;
  auto raise = [&](int l, const std::string& what) {
    level = std::max(level, l);
    problems << (problems.tellp() > 0 ? "; " : "") << what;
  };
  if (limits_.no_input_error_s > 0.0 && silent_s >= limits_.no_input_error_s)
    raise(diagnostic_msgs::DiagnosticStatus::ERROR, "no " + input_ + " for " + std::to_string(int(silent_s)) + " s");
  if (w.received && drop_fraction > limits_.max_drop_fraction)
  {
    std::ostringstream m;
    m << w.dropped_for_tf << " of " << w.received << " dropped for tf, " << w.rejected << " rejected";
    raise(diagnostic_msgs::DiagnosticStatus::WARN, m.str());
  }
  if (limits_.expected_rate_hz > 0.0 && span_s > 0.0 && rate_hz < (1.0 - limits_.rate_tolerance) * limits_.expected_rate_hz)
  {
    std::ostringstream m;
    m.precision(3);
    m << input_ << " at " << rate_hz << " Hz, expected " << limits_.expected_rate_hz;
    raise(diagnostic_msgs::DiagnosticStatus::WARN, m.str());
  }
  if (max_ms > limits_.max_processing_ms)
  {
    std::ostringstream m;
    m.precision(3);
    m << "processing took up to " << max_ms << " ms";
    raise(diagnostic_msgs::DiagnosticStatus::WARN, m.str());
  }
  status.summary(level, level == diagnostic_msgs::DiagnosticStatus::OK ? "ok" : problems.str());
  status.add("input rate [Hz]", rate_hz);
  status.add("expected rate [Hz]", limits_.expected_rate_hz);
  status.add("period [s]", span_s);
  status.add("received", w.received);
  status.add("processed", w.processed);
  status.add("dropped for tf", w.dropped_for_tf);
  status.add("rejected", w.rejected);
  status.add("processing mean [ms]", mean_ms);
  status.add("processing max [ms]", max_ms);
  status.add("processing p50 [ms]", p50_ms);
  status.add("processing p99 [ms]", p99_ms);
  status.add("published", w.published);
  status.add("seconds since last input", silent_s);
  status.add("total received", total_.received);
  status.add("total dropped for tf", total_.dropped_for_tf);
  status.add("total rejected", total_.rejected);
  status.add("total published", total_.published);
  status.add("total processing p50 [ms]", total_percentile_ms(0.5));
  status.add("total processing p99 [ms]", total_percentile_ms(0.99));
  status.add("total processing max [ms]", 1e3 * total_max_s_);
  for (const auto& r : rejected_reasons_)
    status.add("rejected: " + r.first, r.second);
}

}  // namespace v2x_perception
