"""Raw robot logs into bronze Arrow tables: format detection, readers, fast skeleton decoding."""
