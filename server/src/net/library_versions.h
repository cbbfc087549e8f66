// Versions of the network library, for `raystream version` and bug reports. The server
// (net/) is built on libwebsockets; this is its first user.
#pragma once

#include <string>

namespace rs {

std::string libwebsocketsVersion();

}  // namespace rs
