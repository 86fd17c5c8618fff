"""How one leg is flown: from a start to a goal among the buildings, safe and flyable."""
