"""Published data shipped with railseat (see each folder's citation.toml)."""
