main: addx $1, $2, $3
 halt
