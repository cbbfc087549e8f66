// What a session may open: data sources confined to the data root, generators when the
// config allows them, scenes of the scenes folder; all filtered by the session's token.
#pragma once

#include <string>
#include <vector>

#include "net/server_config.h"
#include "render/scene.h"
#include "util/error.h"

namespace rs {

// An error with a protocol code (proto/protocol.md "Errors") and the offending field.
class ProtocolError : public Error {
 public:
  ProtocolError(std::string code, const std::string& message, std::string field = "")
      : Error(message), code_(std::move(code)), field_(std::move(field)) {}
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

 private:
  std::string code_, field_;
};

class DataAccess {
 public:
  explicit DataAccess(const ServerConfig& config);

  // A client's data source to what openData takes: a generator spec (if allowed) or a file
  // path below the data root. Rejects absolute paths, "..", symlinks leading out of the
  // root, missing files and names the grant does not cover. grant: null = no token needed.
  std::string resolve(const std::string& source, const TokenGrant* grant, const std::string& field) const;
  bool allowed(const std::string& name, const TokenGrant* grant) const;

  // Data files under the root (relative names) and scene names, as the grant allows.
  std::vector<std::string> datasets(const TokenGrant* grant) const;
  std::vector<std::string> scenes(const TokenGrant* grant) const;

  // A scene of the scenes folder with its data resolved (absolute paths must lie inside
  // the data root, relative ones are relative to it).
  SceneDesc scene(const std::string& name, const TokenGrant* grant) const;
  // Resolves every object's data of a scene sent by a client.
  void resolveScene(SceneDesc& scene, const TokenGrant* grant) const;

  const std::string& root() const { return root_; }
  // message with the server's own paths hidden: names under the data root relative to it
  // ("brain/t1.nii"), the root itself as "<data root>", the scenes folder as "<scenes>".
  // Every error a session sends goes through it (clients never see where data lives).
  std::string hidePaths(std::string message) const;

 private:
  std::string relativeName(const std::string& absolute) const;
  std::string root_;  // canonical data root
  std::string scenesDir_;
  bool allowGenerators_;
};

}  // namespace rs
