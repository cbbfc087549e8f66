// Errors that reach a user: bad files, configs, messages and cameras.
//
// Expected failures (a corrupt file, an invalid camera) are thrown as rs::Error at the
// point of detection and caught at the CLI or session edge, which prints what() as is.
// The message names the thing (file, field), the bad value and what is allowed.
// Kernels never throw.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace rs {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// An error in one field of a JSON document (util/json_reader.h): field() is its path
// ("viewport", "objects[0].mode"), and the message starts with it ("viewport: ...").
class FieldError : public Error {
 public:
  FieldError(std::string field, const std::string& what) : Error(field + ": " + what), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

// A data set, tree or upsampling that would exceed the memory budget (the server answers
// it with the protocol error "over_budget").
class BudgetError : public Error {
 public:
  using Error::Error;
};

// Builds a message from streamable parts: throw rs::errorf("file '", path, "': ", why).
template <typename... Parts>
Error errorf(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return Error(out.str());
}

}  // namespace rs
