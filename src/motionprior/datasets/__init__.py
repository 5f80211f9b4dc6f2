"""Training datasets: manifests of clips, built once into a packed `.npz`."""
