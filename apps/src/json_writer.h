// A minimal JSON writer for the one-line reports of the `corral` commands.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace corral {

// Builds one compact JSON value; commas are placed by the writer.
class JsonWriter {
 public:
  JsonWriter& BeginObject() { return Open('{'); }
  JsonWriter& EndObject() { return Close('}'); }
  JsonWriter& BeginArray() { return Open('['); }
  JsonWriter& EndArray() { return Close(']'); }
  JsonWriter& Key(std::string_view key);
  JsonWriter& String(std::string_view value);
  JsonWriter& Bool(bool value);
  JsonWriter& Int(long long value);
  // %.<digits>g; NaN and infinities, which JSON cannot hold, become null.
  JsonWriter& Number(double value, int digits = 6);

  const std::string& str() const { return out_; }

 private:
  JsonWriter& Open(char bracket);
  JsonWriter& Close(char bracket);
  void BeforeValue();
  void Quoted(std::string_view s);

  std::string out_;
  std::vector<bool> empty_;  // per open container: nothing written in it yet
  bool after_key_ = false;
};

}  // namespace corral
