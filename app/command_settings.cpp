#include "app/command_settings.h"

namespace clearview::app {

namespace po = boost::program_options;

void addSchemaOptions(po::options_description& options, const SettingsSchema& schema) {
  for (const KeySpec& k : schema.keys()) {
    const std::string help =
        k.doc + " [" + describe(k) + (k.default_value.empty() ? "" : "; default " + k.default_value) + "]";
    options.add_options()(k.key.c_str(), po::value<std::string>(), help.c_str());
  }
}

Settings commandSettings(const SettingsSchema& schema, const po::variables_map& vm) {
  Settings s;
  if (vm.count("config")) s.loadFile(vm["config"].as<std::string>());
  for (const KeySpec& k : schema.keys())
    if (vm.count(k.key)) s.set(k.key, vm[k.key].as<std::string>(), "command line");
  schema.applyDefaults(s);
  schema.check(s);
  return s;
}

}  // namespace clearview::app
