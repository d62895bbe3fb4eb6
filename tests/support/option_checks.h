#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "util/error.h"

namespace defrecon::testing {

// `valid` (the defaults unless given) must pass Check(); with the one change `bad` applied it
// must refuse itself with a defrecon::Error naming `field` ("...: <field>: expected ...").
template <typename Options>
void ExpectRefused(const std::string& field, const std::function<void(Options&)>& bad,
                   Options valid = Options()) {
  EXPECT_NO_THROW(valid.Check());
  Options o = valid;
  bad(o);
  try {
    o.Check();
    ADD_FAILURE() << field << ": a bad value was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(": " + field + ": expected"), std::string::npos)
        << e.what();
  }
}

}  // namespace defrecon::testing
