"""The report layer: margin reports, figures and the paper reproduction."""
