#pragma once

// STL
#include <array>
#include <map>
#include <mutex>
#include <string>
#include <vector>

// ROS
#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

namespace v2x_perception
{
/*!
 * /diagnostics of a nodelet's input -> output path (diagnostic_updater), one status named
 * "<nodelet>: <input> input", every `diagnostic_period` s of ROS time. Per period: input rate
 * against `diagnostic_expected_rate_hz`, inputs processed, dropped for tf, rejected and why,
 * processing time (mean, max, wall clock), outputs published; totals since start.
 *
 * Processing times also as percentiles (p50, p99) of the period and, from a histogram of every
 * input since start (bins of 2 % width), of the whole run: what a 50 Hz benchmark reads.
 *
 * Levels (thresholds are private parameters, read at load):
 * - ERROR: no input for `diagnostic_no_input_error_s` (0 = never);
 * - WARN: more than `diagnostic_max_drop_fraction` of the period's inputs dropped for tf or
 *   rejected; the rate below (1 - `diagnostic_rate_tolerance`) x expected (expected 0 = not
 *   checked); a processing time above `diagnostic_max_processing_ms`;
 * - OK otherwise.
 * Thread-safe: callbacks and the report may run on different threads of a manager.
 */
class InputDiagnostics
{
public:
  struct Thresholds
  {
    double expected_rate_hz = 0.0;
    double rate_tolerance = 0.2;
    double max_drop_fraction = 0.1;
    double max_processing_ms = 10.0;
    double no_input_error_s = 0.0;
  };

  /*! `defaults` are this nodelet's; the parameters override them. */
  InputDiagnostics(ros::NodeHandle& nh, ros::NodeHandle& pnh, const std::string& input, const Thresholds& defaults);

  void received();
  void droppedForTf();
  void rejected(const std::string& reason);
  void processed(double wall_seconds);
  void published(size_t outputs = 1);

private:
  void report(diagnostic_updater::DiagnosticStatusWrapper& status);

  std::string input_;
  Thresholds limits_;
  diagnostic_updater::Updater updater_;
  ros::Timer timer_;

  std::mutex mutex_;
  struct Window
  {
    size_t received = 0, processed = 0, dropped_for_tf = 0, rejected = 0, published = 0;
  } window_, total_;
  std::map<std::string, size_t> rejected_reasons_;  //!< since start
  std::vector<double> period_times_s_;              //!< processing times of this period (mean, max, p50, p99)
  static constexpr int kBins = 1050;                //!< 1 us .. ~1000 s, 2 % per bin
  std::array<size_t, kBins> total_histogram_{};     //!< processing times since start
  double total_max_s_ = 0.0;
  ros::Time window_start_, last_input_, started_;
};

}  // namespace v2x_perception
