#pragma once
// The peer backends: other libraries' implementations behind our Registration interface
// (docs/registration.md "Peer backends"). Private to registration/.
#include <memory>
#include <string>
#include <vector>

#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

#if SYNTHREG_WITH_OPEN3D
/// An open3d_* method (registration/peers/open3d_backend.cpp), nullptr for another name.
/// Throws synthreg::Error for an unknown key or a bad value.
[[nodiscard]] std::unique_ptr<Registration> make_open3d(const std::string& name, const MethodParams& params);
#endif

#if SYNTHREG_WITH_PCL
/// A pcl_* method (registration/peers/pcl_backend.cpp), nullptr for another name.
/// Throws synthreg::Error for an unknown key or a bad value.
[[nodiscard]] std::unique_ptr<Registration> make_pcl(const std::string& name, const MethodParams& params);
#endif

}  // namespace synthreg::reg
