"""Which robot does which goal: the assignment model (`assign`), the travel estimate (`travel`), the
fleet as the dispatcher folds it and its decisions (`book`), and their replay check (`verify`)."""
