"""Pure physics of the inertia-coupled corrugation model (Afferrante & Ciavarella)."""
