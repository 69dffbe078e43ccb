  beq $1, $2, nowhere
 halt
