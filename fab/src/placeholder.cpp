// Placeholder until the first fab source lands; delete when fab/src has real files.
namespace weft::fab { int fabModulePlaceholder() { return 0; } }
