"""Result files: self-describing HDF5 written atomically, with provenance."""
