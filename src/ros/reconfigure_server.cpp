#include "mlg_stereo/ros/reconfigure_server.hpp"

#include <algorithm>
#include <exception>
#include <sstream>

#include <boost/any.hpp>
#include <dynamic_reconfigure/Config.h>
#include <dynamic_reconfigure/ConfigDescription.h>
#include <ros/console.h>

namespace mlg_stereo {
namespace ros1 {
namespace {

double as_double(const boost::any& value, bool is_int) {
  return is_int ? boost::any_cast<int>(value) : boost::any_cast<double>(value);
}

}  // namespace

std::vector<std::string> out_of_range_notes(const StereoDepthConfig& config, const std::string& ns) {
  std::vector<std::string> notes;
  for (const auto& d : StereoDepthConfig::__getParamDescriptions__()) {
    const bool is_int = d->type == "int";
    if (!is_int && d->type != "double") continue;
    boost::any value, lo, hi;
    d->getValue(config, value);
    d->getValue(StereoDepthConfig::__getMin__(), lo);
    d->getValue(StereoDepthConfig::__getMax__(), hi);
    const double v = as_double(value, is_int), min = as_double(lo, is_int), max = as_double(hi, is_int);
    if (v >= min && v <= max) continue;
    std::ostringstream text;
    text << "parameter " << ns << d->name << " = " << v << " is outside [" << min << ", " << max << "]; using "
         << std::min(std::max(v, min), max);
    notes.push_back(text.str());
  }
  return notes;
}

ReconfigureServer::ReconfigureServer(boost::recursive_mutex& mutex, const ros::NodeHandle& nh)
    : mutex_(mutex), nh_(nh) {
  boost::recursive_mutex::scoped_lock lock(mutex_);
  descriptions_pub_ = nh_.advertise<dynamic_reconfigure::ConfigDescription>("parameter_descriptions", 1, true);
  descriptions_pub_.publish(StereoDepthConfig::__getDescriptionMessage__());
  updates_pub_ = nh_.advertise<dynamic_reconfigure::Config>("parameter_updates", 1, true);
  config_ = StereoDepthConfig::__getDefault__();
  config_.__fromServer__(nh_);
  initial_notes_ = out_of_range_notes(config_, nh_.getNamespace() + "/");
  config_.__clamp__();
  publish(config_);
  set_service_ = nh_.advertiseService("set_parameters", &ReconfigureServer::on_set_parameters, this);
}

void ReconfigureServer::set_callback(Callback callback) {
  boost::recursive_mutex::scoped_lock lock(mutex_);
  callback_ = std::move(callback);
  StereoDepthConfig config = config_;
  call(config, ~0u, initial_notes_);  // at start everything has changed
  publish(config);
}

bool ReconfigureServer::on_set_parameters(dynamic_reconfigure::Reconfigure::Request& request,
                                          dynamic_reconfigure::Reconfigure::Response& response) {
  boost::recursive_mutex::scoped_lock lock(mutex_);
  StereoDepthConfig config = config_;
  config.__fromMessage__(request.config);
  const std::vector<std::string> clamped = out_of_range_notes(config, nh_.getNamespace() + "/");
  config.__clamp__();
  call(config, config_.__level__(config), clamped);
  publish(config);
  config.__toMessage__(response.config);
  return true;
}

void ReconfigureServer::call(StereoDepthConfig& config, uint32_t level, const std::vector<std::string>& clamped) {
  if (!callback_) return;
  try {
    callback_(config, level, clamped);
  } catch (const std::exception& e) {
    ROS_WARN("%s: reconfigure callback failed: %s", nh_.getNamespace().c_str(), e.what());
  }
}

void ReconfigureServer::publish(const StereoDepthConfig& config) {
  config_ = config;
  config_.__toServer__(nh_);
  dynamic_reconfigure::Config message;
  config_.__toMessage__(message);
  updates_pub_.publish(message);
}

}  // namespace ros1
}  // namespace mlg_stereo
