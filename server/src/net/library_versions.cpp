#include "net/library_versions.h"

#include <libwebsockets.h>

namespace rs {

std::string libwebsocketsVersion() { return lws_get_library_version(); }

}  // namespace rs
