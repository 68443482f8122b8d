// Placeholder until the first render source lands; delete when render/src has real files.
namespace weft::render { int renderModulePlaceholder() { return 0; } }
