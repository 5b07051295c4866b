# A mesh file embedded in a message.

# The filename is used for both debug purposes and to provide a file extension
# for whatever parser is used.
string filename

# The raw data of the file.
uint8[] data
