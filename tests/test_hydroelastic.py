"""drake_pinch.backends.hydroelastic: the SAP plant with hydroelastic tips, its contact reporter."""

