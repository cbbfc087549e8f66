// The JSON answers a session sends that depend on no scene (proto/protocol.md and
// server_messages.schema.json): welcome, stream, stats, pong, error.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "net/requests.h"

namespace rs {

class AccelCache;
class DataCache;
struct Metrics;

// A 4x4 matrix as the protocol sends it: 16 numbers, column-major.
nlohmann::json matrixJson(const Mat4d& m);
nlohmann::json errorJson(const std::string& code, const std::string& message, const std::string& field,
                         const std::string& request);
// The stream settings in effect: welcome's "stream"; with "type": "stream" the answer to set_stream.
nlohmann::json streamJson(const StreamState& s);
nlohmann::json welcomeJson(const ServerConfig& config, uint64_t session, const std::vector<std::string>& scenes,
                           const std::vector<std::string>& datasets, const StreamState& stream);
nlohmann::json pongJson(std::optional<double> t);
// Every colour map the server knows, for the page: [{"name", "colors": 256 x "rrggbb"}].
nlohmann::json colormapsJson();
nlohmann::json statsJson(const Metrics& metrics, const AccelCache& accel, const DataCache& data);

}  // namespace rs
