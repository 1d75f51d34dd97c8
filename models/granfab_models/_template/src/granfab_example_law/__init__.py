"""An example granfab law plugin (copy the folder that holds this package to start your own)."""
