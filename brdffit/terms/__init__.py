"""The terms BRDF models are built from: Fresnel factors (`fresnel`), microfacet distributions with their
Smith Λ (`ndf`) and shadowing-masking functions (`shadowing`). Pure JAX functions of cosines and parameters."""
