// Expectations on the one clear error bad input gets: the right exception type,
// and a message holding every given piece (the file name, the place, the problem).
#pragma once

#include "util/errors.h"

#include <gtest/gtest.h>

#include <functional>
#include <initializer_list>
#include <string>

namespace flowscene::testing {

template <typename Error>
void expect_error(const std::function<void()>& f, std::initializer_list<std::string> pieces, const char* name) {
  try {
    f();
    ADD_FAILURE() << "no " << name << " thrown";
  } catch (const Error& e) {
    const std::string m = e.what();
    for (const auto& p : pieces) EXPECT_NE(m.find(p), std::string::npos) << "'" << p << "' not in: " << m;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception: " << e.what();
  }
}

inline void expect_input_error(const std::function<void()>& f, std::initializer_list<std::string> pieces) {
  expect_error<InputError>(f, pieces, "InputError");
}
inline void expect_usage_error(const std::function<void()>& f, std::initializer_list<std::string> pieces) {
  expect_error<UsageError>(f, pieces, "UsageError");
}

}  // namespace flowscene::testing
