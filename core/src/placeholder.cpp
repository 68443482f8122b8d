// Placeholder until the first core source lands.
namespace weft { int coreModulePlaceholder() { return 0; } }
